-- A human-vibration meter's logged values (the B&K 4447's or a Svantek's per-second
-- export: weighted r.m.s., MTVV, VDV and peak per axis per interval) are a stream of
-- their own kind, compared with the Arduino's own values over the same intervals.
-- 'samples' is every stream before this one. A logged-values stream holds intervals,
-- never sample chunks; every metric is nullable (a meter need not export all four).
alter table streams add column kind text not null default 'samples'
    constraint streams_kind_check check (kind in ('samples', 'logged_values'));
create table logged_intervals (
    stream_id integer not null references streams (id) on delete cascade,
    seq integer not null,
    t_s double precision not null,
    duration_s double precision not null constraint logged_intervals_duration_check check (duration_s > 0),
    a_w_x double precision, a_w_y double precision, a_w_z double precision,
    mtvv_x double precision, mtvv_y double precision, mtvv_z double precision,
    vdv_x double precision, vdv_y double precision, vdv_z double precision,
    peak_x double precision, peak_y double precision, peak_z double precision,
    constraint logged_intervals_pkey primary key (stream_id, seq)
);
-- A sensor's frequency response, measured against a reference beside it (a sweep on
-- a shaker): per axis the one-third-octave band ratios and H1 with their coherence,
-- from the session's sensor agreement, kept with the sensor (newest first).
create table sensor_frequency_responses (
    id integer primary key,
    sensor_id integer not null references sensors (id) on delete cascade,
    created_at text not null,
    session_id integer,
    test_stream_id integer,
    reference_stream_id integer,
    response text not null
);
create index sensor_frequency_responses_sensor on sensor_frequency_responses (sensor_id, id);
-- The axes a stream measured, a subset of 'xyz' in order: a professional chain's
-- WAV or UFF58 file may hold one or two (a stored absent axis is zero and reads as
-- null); every stream before this one measured all three.
alter table streams add column axes text not null default 'xyz'
    constraint streams_axes_check check (axes in ('xyz', 'xy', 'xz', 'yz', 'x', 'y', 'z'));
