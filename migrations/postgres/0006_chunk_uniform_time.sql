-- The sample period of a chunk whose times are uniform (t_i = t_start_s + i·dt,
-- exactly as its header holds them; 0 for a one-sample chunk), NULL otherwise and for
-- chunks stored before this migration. With it the passes of an analysis over a
-- stream's times read no payload (the column is in the row, the payload in TOAST).
alter table sample_chunks add column uniform_dt_s double precision;
