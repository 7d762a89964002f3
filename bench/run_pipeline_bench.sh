#!/usr/bin/env bash
# Pipeline benchmark: Vibrolab's analysis core against the numpy/scipy peer
# (shared/bench/peer_pipeline.py) on the *same* recording, in one invocation,
# alternating the two programs round by round so both see the same machine load.
#
#   bench/run_pipeline_bench.sh [--hours H] [--fs HZ] [--rounds R] [--runs K]
#                               [--variants tuned|idiomatic,tuned]
#
# 1. Installs bench/requirements.txt (pinned numpy, scipy) into a venv
#    ($BENCH_VENV, default bench/.venv) with pip.
# 2. Has the peer write its own seeded recording (--save-npy, (n, 3) float64).
# 3. Builds the Rust bench (analysis/benches/pipeline.rs, release profile).
# 4. R rounds; each runs both programs (order swapped every round), each doing
#    one warm-up and K timed runs and reporting its median.
# 5. Prints per-round medians, the median of the per-round ratios peer/rust
#    (against the peer's tuned variant), peak memory and both sets of results.
#
# Environment: VIBROLAB_SHARED (default: ../shared next to the repo, else
# /work/shared), BENCH_VENV, BENCH_OUT (default bench/out), CARGO_TARGET_DIR.
set -euo pipefail

repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
hours=1
fs=1000
rounds=5
runs=3
variants=tuned
while [ $# -gt 0 ]; do
    case "$1" in
        --hours) hours="$2"; shift 2 ;;
        --fs) fs="$2"; shift 2 ;;
        --rounds) rounds="$2"; shift 2 ;;
        --runs) runs="$2"; shift 2 ;;
        --variants) variants="$2"; shift 2 ;;
        -h|--help) sed -n '2,19p' "$0"; exit 0 ;;
        *) echo "unknown argument $1" >&2; exit 2 ;;
    esac
done
case ",$variants," in *,tuned,*) ;; *) echo "--variants must include tuned (the ratio's reference)" >&2; exit 2 ;; esac

# 1.-2. The peer, the Python environment and the recording (bench/common.sh).
source "$repo/bench/common.sh"

# 3. The Rust bench binary.
exe="$(cd "$repo" && cargo bench -p vibrolab-analysis --bench pipeline --no-run 2>&1 \
    | sed -n 's/.*Executable .*(\(.*\)).*/\1/p' | tail -1)"
[ -x "$exe" ] || { echo "could not build the pipeline bench" >&2; exit 1; }

# 4. Alternating rounds.
rm -f "$out"/rust_round*.json "$out"/peer_round*.json
run_rust() { "$exe" --npy "$rec" --fs "$fs" --runs "$runs" --json "$out/rust_round$1.json" > "$out/rust_round$1.txt"; }
run_peer() {
    "$py" "$peer" --hours "$hours" --fs "$fs" --runs "$runs" --variants "$variants" --no-tracemalloc \
        --json "$out/peer_round$1.json" > "$out/peer_round$1.txt"
}
for r in $(seq 1 "$rounds"); do
    if [ $((r % 2)) -eq 1 ]; then run_rust "$r"; run_peer "$r"; else run_peer "$r"; run_rust "$r"; fi
    echo "# round $r of $rounds done"
done

# 5. Summary.
"$py" - "$out" "$rounds" "$variants" <<'PY'
import json, statistics, sys
out, rounds, variants = sys.argv[1], int(sys.argv[2]), sys.argv[3].split(",")
rust = [json.load(open(f"{out}/rust_round{r}.json")) for r in range(1, rounds + 1)]
peer = [json.load(open(f"{out}/peer_round{r}.json")) for r in range(1, rounds + 1)]
print("\n%-6s %12s %s %10s" % ("round", "rust s", " ".join("%12s" % (v + " s") for v in variants), "tuned/rust"))
ratios = []
for r, (a, b) in enumerate(zip(rust, peer), 1):
    rt = a["median_s"]["total"]
    pt = {v: b["timings"][v]["median"]["total"] for v in variants}
    ratios.append(pt["tuned"] / rt)
    print("%-6d %12.4f %s %10.2f" % (r, rt, " ".join("%12.4f" % pt[v] for v in variants), ratios[-1]))
rust_med = statistics.median(a["median_s"]["total"] for a in rust)
print("\nmedian over rounds: rust %.4f s; %s" % (rust_med, ", ".join(
    "%s %.4f s" % (v, statistics.median(b["timings"][v]["median"]["total"] for b in peer)) for v in variants)))
ratio = statistics.median(ratios)
print("speed-up vs tuned scipy (median of same-round ratios): %.2fx  [target >= 3x: %s]"
      % (ratio, "met" if ratio >= 3 else "NOT met"))
# On a loaded machine both programs wait for a CPU; their CPU times do not.
peer_cpu = [statistics.median(r["total"] * r["cpu_share"] for r in b["timings"]["tuned"]["all_runs"]) for b in peer]
cpu_ratios = [pc / a["cpu_s_median"] for pc, a in zip(peer_cpu, rust)]
print("CPU-time speed-up vs tuned scipy (median of same-round ratios): %.2fx (rust %.4f s, tuned %.4f s CPU)"
      % (statistics.median(cpu_ratios), statistics.median(a["cpu_s_median"] for a in rust), statistics.median(peer_cpu)))
stage = {k: statistics.median(a["median_s"][k] for a in rust) for k in rust[0]["median_s"]}
print("rust stages (median s): " + ", ".join("%s %.4f" % kv for kv in stage.items())
      + "; Wh weighting alone %.4f" % statistics.median(a["weighting_only_s"] for a in rust))
ps = {k: statistics.median(b["timings"]["tuned"]["median"][k] for b in peer)
      for k in peer[0]["timings"]["tuned"]["median"] if k not in ("cpu_share", "sys_s")}
print("peer tuned stages (median s): " + ", ".join("%s %.4f" % kv for kv in ps.items()))
inp = rust[0]["input_mib"]
hwm = max(a["vm_hwm_mib"]["after_runs"] for a in rust)
print("\npeak memory (VmHWM) rust: %.0f MiB = %.2f x input (%.1f MiB)  [target < 2x: %s]; after loading only %.0f MiB"
      % (hwm, hwm / inp, inp, "met" if hwm < 2 * inp else "NOT met", rust[0]["vm_hwm_mib"]["after_loading"]))
print("peak memory (ru_maxrss) peer: %.0f MiB = %.2f x input"
      % (max(b["memory_mib"]["maxrss_after_runs"] for b in peer), max(b["memory_mib"]["maxrss_after_runs"] for b in peer) / inp))
a, b = rust[-1]["results"], peer[-1]["results"]
print("\nresults (rust exact-|H| FIR Wh vs peer bilinear Wh; they differ where the bilinear design is off):")
print("  a_hv  %.4f vs %.4f m/s^2;  A(8) %.4f vs %.4f m/s^2" % (a["a_hv_m_s2"], b["a_hv"], a["a8_m_s2"], b["A8"]))
for key, pk in (("rms_m_s2", "rms"), ("mtvv_m_s2", "mtvv"), ("vdv_m_s1_75", "vdv")):
    print("  %-5s %s vs %s" % (pk, ["%.4f" % v for v in a[key]], ["%.4f" % v for v in b[pk]]))
print("  peaks x Hz %s vs %s" % ([round(v, 2) for v in a["peaks_x_hz"]], [round(p[0], 2) for p in b["peaks_hz_psd"][0]]))
PY
