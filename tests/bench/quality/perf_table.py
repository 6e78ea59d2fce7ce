#!/usr/bin/env python3
"""bench-tables: runs the benchmarks of the tracer, the processor and the plugin, and
prints their figures as one table.

    perf_table.py --bench-tracer B --bench-sampler S --pixent-trace T --pixent-sample P
                  --plugin-dir D --scene SCENE --work DIR [--threads N]
                  [--width W] [--height H]

bench-tracer and bench-sampler print their own figures; this script reads them off their
output. The plugin has no benchmark executable of its own: here oiiotool reads the maps of
a deep file through pixent.imageio, against pixent-sample computing the same maps.
"""
import argparse
import os
import re
import subprocess
import sys
import time


def run(cmd, env=None):
    """The command's output, its wall seconds and its peak RSS in MiB."""
    t0 = time.monotonic()
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                         env=env)
    out = p.stdout.read()
    _, status, usage = os.wait4(p.pid, 0)
    seconds = time.monotonic() - t0
    p.returncode = os.waitstatus_to_exitcode(status)
    if p.returncode != 0:
        sys.stderr.write(out)
        raise SystemExit(f"bench-tables: {cmd[0]}: exit status {p.returncode}")
    return out, seconds, usage.ru_maxrss / 1024


def median(values):
    v = sorted(values)
    return v[len(v) // 2] if len(v) % 2 else (v[len(v) // 2 - 1] + v[len(v) // 2]) / 2


def figures_of(text, bench):
    """(bench, what, figure) for each line of a benchmark's output that carries a number:
    the line is split at its first ": " followed by a number that has more than one word
    before it."""
    rows = []
    for line in text.splitlines():
        line = " ".join(line.split())
        if not re.search(r"\d", line):
            continue
        m = re.match(r"^(.*?) \| bare rtcIntersect1 ([\d.]+) Mrays/s \| path tracer "
                     r"([\d.]+) Mrays/s(.*?)\| ratio ([\d.]+)(.*)$", line)
        if m:
            name = m.group(1)
            rows.append((bench, f"{name}: bare rtcIntersect1", f"{m.group(2)} Mrays/s"))
            rows.append((bench, f"{name}: path tracer", f"{m.group(3)} Mrays/s{m.group(4)}".strip()))
            rows.append((bench, f"{name}: ratio", f"{m.group(5)}{m.group(6)}"))
            continue
        if line.startswith(bench + ": "):
            rows.append((bench, "setting", line[len(bench) + 2:]))
            continue
        cuts = [m.start() for m in re.finditer(r": (?=[-+.\d])", line) if " " in line[:m.start()]]
        if cuts:
            rows.append((bench, line[:cuts[0]], line[cuts[0] + 2:]))
        else:
            rows.append((bench, line, ""))
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bench-tracer", required=True)
    ap.add_argument("--bench-sampler", required=True)
    ap.add_argument("--pixent-trace", required=True)
    ap.add_argument("--pixent-sample", required=True)
    ap.add_argument("--plugin-dir", required=True)
    ap.add_argument("--scene", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--width", type=int, default=512)
    ap.add_argument("--height", type=int, default=0, help="of the deep file (0: the scene's)")
    ap.add_argument("--tracer-args", default="", help="more arguments of bench-tracer")
    ap.add_argument("--sampler-args", default="", help="more arguments of bench-sampler")
    a = ap.parse_args()
    os.makedirs(a.work, exist_ok=True)

    rows = []
    out = run([a.bench_tracer, "--threads", str(a.threads)] + a.tracer_args.split())[0]
    rows += figures_of(out, "bench-tracer")
    out = run([a.bench_sampler] + a.sampler_args.split())[0]
    rows += figures_of(out, "bench-sampler")

    # The plugin: the maps of an 8-ray deep file through oiiotool, each read in turn with
    # pixent-sample and the ratio taken in each round; medians of five rounds.
    deep = os.path.join(a.work, "pass1.deep.exr")
    run([a.pixent_trace, a.scene, "-o", os.path.join(a.work, "pass1.exr"), "--deep", deep,
         "--spp", "8", "--width", str(a.width), "--seed", "1", "--quiet",
         "--threads", str(a.threads)] + (["--height", str(a.height)] if a.height else []))
    env = dict(os.environ, OIIO_LIBRARY_PATH=a.plugin_dir)
    oiiotool = ["oiiotool", "--threads", str(a.threads)]
    reads = [
        ("oiiotool FILE.pixent --ch CB -o cb.exr (every channel read)",
         [deep + ".pixent", "--ch", "CB"]),
        ("oiiotool -i:ch=CB FILE.pixent -o cb.exr (channel CB read)",
         ["-i:ch=CB", deep + ".pixent"]),
        ("oiiotool -iconfig pixent:channels CB FILE.pixent -o cb.exr (CB named at the open)",
         ["-iconfig", "pixent:channels", "CB", deep + ".pixent"]),
    ]
    sample_cmd = [a.pixent_sample, deep, "--maps", os.path.join(a.work, "maps.exr"),
                  "--quiet", "--threads", str(a.threads)]
    figures = {what: [] for what, _ in reads}
    samples = []
    run(sample_cmd)
    for _ in range(5):
        for what, args in reads:
            _, seconds, peak = run(oiiotool + args + ["-o", os.path.join(a.work, "cb.exr")],
                                   env)
            _, s_seconds, s_peak = run(sample_cmd)
            figures[what].append((seconds, peak, seconds / s_seconds, peak / s_peak))
            samples.append((s_seconds, s_peak))
    size = os.path.getsize(deep) / 2**20
    shape = f"{a.width}x{a.height}" if a.height else f"{a.width} wide"
    rows.append(("plugin", f"deep file: {shape}, 8 rays a pixel", f"{size:.1f} MiB"))
    rows.append(("plugin", "pixent-sample FILE --maps M.exr",
                 f"{median([t for t, _ in samples]):.2f} s, "
                 f"{median([m for _, m in samples]):.0f} MiB"))
    for what, _ in reads:
        f = figures[what]
        rows.append(("plugin", what,
                     f"{median([x[0] for x in f]):.2f} s, {median([x[1] for x in f]):.0f} MiB; "
                     f"against pixent-sample {median([x[2] for x in f]):.2f}x the time, "
                     f"{median([x[3] for x in f]):.2f}x the peak"))

    w0 = max(len(r[0]) for r in rows)
    w1 = max(len(r[1]) for r in rows)
    print(f"| {'benchmark':<{w0}} | {'what':<{w1}} | figure |")
    print(f"|{'-' * (w0 + 2)}|{'-' * (w1 + 2)}|---|")
    for b, what, fig in rows:
        print(f"| {b:<{w0}} | {what:<{w1}} | {fig} |")


if __name__ == "__main__":
    main()
