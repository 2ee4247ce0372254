"""Our networks against the PyTorch anchor (torch_networks.py), in one run on one machine.

Runs each stage in both, ours through `metahandles bench-nets`, PyTorch in a fresh process per
stage, and prints one table: median time, speed-up, peak resident memory and its ratio. With
--train-data it also times the cpu preset's full iteration (`metahandles train`, 40 iterations,
median of iterations 6 to 40), and with --paper the paper preset's, and prints how they split
and their peak memory.

    python bench_nets_vs_torch.py --cli target/release/metahandles --torch-python .venv-torch/bin/python \
        --stages infer_b1,train_b8 --train-data data/sym-sh3d-chair
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent


def ours(cli, stage, runs, threads):
    env = dict(os.environ, RAYON_NUM_THREADS=str(threads))
    if stage == "infer_b1":
        args = ["--runs", str(runs), "--batch", "0"]
    else:
        args = ["--runs", "0", "--batch", stage[len("train_b") :], "--train-runs", str(runs)]
    out = subprocess.run([cli, "bench-nets", *args], env=env, check=True, capture_output=True, text=True).stdout
    fields = dict(kv.split("=", 1) for line in out.splitlines() for kv in line.split())
    return {"ms": float(fields[f"{stage}_ms"]), "peak_rss_mb": float(fields[f"{stage}_peak_rss_mb"])}


def anchor(python, stage, runs, threads):
    script = HERE / "torch_networks.py"
    cmd = [python, str(script), "--stage", stage, "--runs", str(runs), "--threads", str(threads)]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def peak_of(cmd, env):
    """Runs cmd in a child of a fresh Python process, so the peak resident memory that process
    sees of its children is the command's own (MB)."""
    probe = "import resource, subprocess, sys; subprocess.run(sys.argv[1:], check=True, capture_output=True); "
    probe += "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024)"
    out = subprocess.run([sys.executable, "-c", probe, *cmd], env=env, check=True, capture_output=True, text=True)
    return float(out.stdout.strip())


def preset_iteration(cli, data, threads, preset, iterations, skip):
    """Median seconds of a preset's iterations after the first `skip`, of each stage the log
    records, and the run's peak resident memory (MB)."""
    env = dict(os.environ, RAYON_NUM_THREADS=str(threads))
    with tempfile.TemporaryDirectory() as out:
        cmd = [cli, "train", *(x for d in data for x in ("--data", d)), "--out", out, "--category", "bench"]
        cmd += ["--preset", preset, "--iterations", str(iterations), "--checkpoint-every", str(iterations)]
        peak = peak_of(cmd, env)
        records = [json.loads(line) for line in open(Path(out) / "log.jsonl")][skip:]
    split = {k: statistics.median(r["stages"][k] for r in records) for k in sorted(records[0]["stages"])}
    return statistics.median(r["seconds"] for r in records), split, peak


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cli", required=True)
    ap.add_argument("--torch-python", required=True)
    ap.add_argument("--stages", default="infer_b1,train_b8,train_b39")
    ap.add_argument("--runs", type=int, default=3, help="timed runs per stage (inference: 10)")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--train-data", action="append", default=[], help="dataset(s) for the presets' iterations")
    ap.add_argument("--paper", action="store_true", help="also the paper preset's iteration (minutes)")
    a = ap.parse_args()
    rows = []
    for stage in a.stages.split(","):
        runs = 10 if stage == "infer_b1" else a.runs
        # the anchor first, then ours, so that neither runs on a machine the other left warm
        t = anchor(a.torch_python, stage, runs, a.threads)
        o = ours(a.cli, stage, runs, a.threads)
        rows.append((stage, o, t))
        print(f"{stage}: ours {o['ms']:.0f} ms, torch {t['ms']:.0f} ms", file=sys.stderr, flush=True)
    print(f"threads {a.threads}; torch {rows[0][2]['torch'] if rows else '?'}")
    print(f"{'stage':<10} {'ours ms':>9} {'torch ms':>9} {'speed-up':>8} {'ours MB':>8} {'torch MB':>9} {'memory':>7}")
    for stage, o, t in rows:
        print(
            f"{stage:<10} {o['ms']:>9.0f} {t['ms']:>9.0f} {t['ms'] / o['ms']:>7.2f}x "
            f"{o['peak_rss_mb']:>8.0f} {t['peak_rss_mb']:>9.0f} {o['peak_rss_mb'] / t['peak_rss_mb']:>6.2f}x"
        )
    if a.train_data:
        # the cpu preset: median of iterations 6 to 40; the paper preset (batch 39, p 4096):
        # iterations 2 and 3
        for preset, iterations, skip in [("cpu", 40, 5), ("paper", 3, 1)][: 2 if a.paper else 1]:
            seconds, split, peak = preset_iteration(a.cli, a.train_data, a.threads, preset, iterations, skip)
            parts = ", ".join(f"{k} {v:.3f}" for k, v in split.items())
            print(f"{preset} preset iteration {seconds:.3f} s, peak {peak:.0f} MB ({parts})")

if __name__ == "__main__":
    main()
