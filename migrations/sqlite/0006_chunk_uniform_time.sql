-- The sample period of a chunk whose times are uniform (t_i = t_start_s + i·dt,
-- exactly as its header holds them; 0 for a one-sample chunk), NULL otherwise and for
-- chunks stored before this migration. With it the passes of an analysis over a
-- stream's times read no payload: 3.6 M stamps are 900 rows of this index.
alter table sample_chunks add column uniform_dt_s double precision;
create index sample_chunks_times on sample_chunks (stream_id, seq, sample_count, t_start_s, uniform_dt_s);
