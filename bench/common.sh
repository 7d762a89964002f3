# Sourced by bench/run_pipeline_bench.sh and bench/run_product_bench.sh, after they set
# $repo, $hours and $fs: finds the scipy peer, prepares the pinned Python venv and has
# the peer write its seeded recording (cached per duration and rate).
#
# Sets: shared, peer, venv, out, py, rec.
# Environment: VIBROLAB_SHARED (default: ../shared next to the repo, else /work/shared),
# BENCH_VENV (default bench/.venv), BENCH_OUT (default bench/out).

shared="${VIBROLAB_SHARED:-}"
if [ -z "$shared" ]; then
    if [ -f "$repo/../shared/bench/peer_pipeline.py" ]; then shared="$(cd "$repo/../shared" && pwd)"; else shared=/work/shared; fi
fi
peer="$shared/bench/peer_pipeline.py"
[ -f "$peer" ] || { echo "peer not found: $peer (set VIBROLAB_SHARED)" >&2; exit 1; }
venv="${BENCH_VENV:-$repo/bench/.venv}"
out="${BENCH_OUT:-$repo/bench/out}"
mkdir -p "$out"

# The Python environment.
if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
fi
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r "$repo/bench/requirements.txt"
py="$venv/bin/python"

# The recording, written by the peer itself.
rec="$out/rec_${hours}h_${fs}hz.npy"
if [ ! -f "$rec" ]; then
    echo "# writing the peer's recording to $rec"
    "$py" "$peer" --hours "$hours" --fs "$fs" --runs 1 --variants tuned --no-tracemalloc --save-npy "$rec" > /dev/null
fi
