-- The calibration applied to a stream's samples: a snapshot of its sensor's
-- calibration, taken when the first samples are stored (or set explicitly). The
-- chunks keep the raw values as received; reads apply this snapshot, so the raw
-- values stay recoverable and every calibrated figure is reproducible.
alter table streams add column calibration text;
