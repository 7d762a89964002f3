-- The identity of a stream's stored samples, kept up to date as chunks are committed:
-- a SHA-256 chain over the chunk payloads in order (d0 = SHA-256("vibrolab stream v1"),
-- d(k+1) = SHA-256(d(k) || SHA-256(payload k))) and the number of chunks it covers.
-- Cached analyses are keyed on it, so answering one from the cache reads no sample.
-- NULL for streams stored before this migration: computed from their chunks on first use.
alter table streams add column content_digest text;
alter table streams add column content_chunks bigint;
