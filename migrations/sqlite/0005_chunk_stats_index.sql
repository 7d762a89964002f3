-- A stream's sample count and time span are sums and extremes over its chunks
-- (`select_streams` in server/src/db/streams.rs). With the chunks' counts and
-- times in the index, they are read from the index alone, without a lookup per
-- chunk into the table: 22 500 chunks (8 h at 3.2 kHz) in a few milliseconds
-- instead of ~60, so a cached analysis of a shift is answered in under 20 ms.
create index sample_chunks_stats on sample_chunks (stream_id, sample_count, t_start_s, t_end_s);
