-- A stream's sample count and time span are sums and extremes over its chunks
-- (`select_streams` in server/src/db/streams.rs). With the chunks' counts and
-- times in the index, they are read by an index-only scan, without a lookup per
-- chunk into the table, so a cached analysis of a shift is answered in under 20 ms.
create index sample_chunks_stats on sample_chunks (stream_id) include (sample_count, t_start_s, t_end_s);
