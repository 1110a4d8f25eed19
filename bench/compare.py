"""Ours against MuJoCo Warp on one card, in one call: our physics bench for this tree (and with
`--before DIR` for an older tree, e.g. `git archive 50fd47a | tar -x -C .before`) and `bench.mujoco_warp`,
at each env count without and with flat-ground contacts. Each engine and contact setting runs in its
own subprocess (the tree's own code on PYTHONPATH), cut at `--timeout` s or at what is left of
`--budget` s, keeping the points it finished. Writes bench/results/<date>-<device>.json (and a copy
under $OUT when that is set): one row per (engine, envs, contacts); prints a table last.

    python -m bench.compare --before .before --before-commit 50fd47a --envs 1 64 1024 4096 16384 --seconds 1

Split over calls with `--engines` and `--envs`; fold earlier results files of the same card in with
`--merge FILE ...` (with `--engines` and nothing after it, only merges).
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ENGINES = ("warp-regail", "warp-regail-before", "mujoco_warp")


def tree_commit(tree: str) -> str:
    """HEAD of a checkout with its own .git; "unknown" for an exported tree."""
    if not os.path.exists(os.path.join(tree, ".git")):
        return "unknown"
    result = subprocess.run(["git", "-C", tree, "rev-parse", "--short", "HEAD"], capture_output=True, text=True)
    return result.stdout.strip() or "unknown"


def run_json_lines(argv: list[str], tree: str, timeout: float) -> list[dict]:
    """The JSON objects a bench prints one per line, also those printed before it was cut off."""
    env = dict(os.environ, PYTHONUNBUFFERED="1", PYTHONPATH=os.pathsep.join(filter(None, [tree, os.environ.get("PYTHONPATH")])))
    start = time.perf_counter()
    try:
        result = subprocess.run(argv, cwd=tree, env=env, stdout=subprocess.PIPE, timeout=timeout)
        stdout, note = result.stdout, "" if result.returncode == 0 else f", exit status {result.returncode}"
    except subprocess.TimeoutExpired as expired:
        stdout, note = expired.stdout or b"", f", cut off at {timeout:.0f} s"
    rows = [json.loads(line) for line in stdout.decode().splitlines() if line.startswith("{")]
    print(f"[{time.perf_counter() - start:.0f} s{note}] (cd {tree} && {shlex.join(['python', *argv[1:]])})", flush=True)
    return rows


def our_rows(engine: str, tree: str, commit: str, envs: list[int], contacts: bool, args, timeout: float) -> list[dict]:
    # The bench moved from bench/physics.py to warp_regail/tools/bench.py; same flags and output.
    module = "warp_regail.tools.bench" if os.path.exists(os.path.join(tree, "warp_regail", "tools", "bench.py")) else "bench.physics"
    argv = [sys.executable, "-m", module, "--device", args.device, "--envs", *map(str, envs), "--seconds", str(args.seconds)]
    argv += ["--contacts", "--terrain", "flat"] if contacts else []
    argv += shlex.split(args.flags) if engine == "warp-regail" else []  # the before tree may lack them
    command = f"(cd {os.path.relpath(tree, ROOT)} && {shlex.join(['python', *argv[1:]])})"
    return [{"engine": engine, "envs": run["envs"], "contacts": run["contacts"], "substeps_per_s": run["env_substeps_per_s"],
             "device_name": run["device_name"], "command": command, "commit": commit,
             "control_steps": run["control_steps"], "seconds": run["seconds"], "env_minor": run.get("env_minor", False),
             "fused": run.get("fused", False), "lanes": run.get("lanes")}
            for run in run_json_lines(argv, tree, timeout)]


def mujoco_warp_rows(commit: str, envs: list[int], contacts: bool, args, timeout: float) -> list[dict]:
    argv = [sys.executable, "-m", "bench.mujoco_warp", "--device", args.device, "--envs", *map(str, envs),
            "--contacts", "on" if contacts else "off", "--seconds", str(args.seconds)]
    command = shlex.join(["python", *argv[1:]])
    return [{"engine": "mujoco_warp", "envs": run["envs"], "contacts": run["contacts"], "substeps_per_s": run["steps_per_s"],
             "device_name": run["device_name"], "command": command, "commit": commit, "version": run["version"],
             "steps": run["steps"], "jit_s": run["jit_s"], "converged_worlds": run["converged_worlds"],
             "overflow_worlds": run["overflow_worlds"], "contacts_per_world": run["contacts_per_world"]}
            for run in run_json_lines(argv, ROOT, timeout)]


def with_ratios(rows: list[dict]) -> list[dict]:
    """Ours over MuJoCo Warp at the same (envs, contacts), on our rows."""
    peer = {(row["envs"], row["contacts"]): row["substeps_per_s"] for row in rows if row["engine"] == "mujoco_warp"}
    for row in rows:
        if row["engine"] != "mujoco_warp":
            rate = peer.get((row["envs"], row["contacts"]))
            row["ratio_vs_mujoco_warp"] = None if rate is None else row["substeps_per_s"] / rate
    return sorted(rows, key=lambda row: (row["contacts"], row["envs"], ENGINES.index(row["engine"])))


def table(rows: list[dict]) -> str:
    def rate(value):
        return "–" if value is None else f"{value / 1e6:.2f}M" if value >= 1e6 else f"{value / 1e3:.1f}k" if value >= 1e3 else f"{value:.0f}"

    def ratio(value):
        return "–" if value is None else f"{value:.3g}"

    by_key = {(row["engine"], row["envs"], row["contacts"]): row for row in rows}
    lines = ["| contacts | envs | ours | ours before | MuJoCo Warp | ours / MJW | before / MJW |", "|---|---|---|---|---|---|---|"]
    for contacts, envs in sorted({(row["contacts"], row["envs"]) for row in rows}):
        ours, before, peer = (by_key.get((engine, envs, contacts), {}) for engine in ENGINES)
        lines.append(f"| {'flat' if contacts else 'off'} | {envs} | {rate(ours.get('substeps_per_s'))} | {rate(before.get('substeps_per_s'))} "
                     f"| {rate(peer.get('substeps_per_s'))} | {ratio(ours.get('ratio_vs_mujoco_warp'))} | {ratio(before.get('ratio_vs_mujoco_warp'))} |")
    return "\n".join(lines)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--engines", nargs="*", choices=ENGINES, default=list(ENGINES))
    parser.add_argument("--envs", type=int, nargs="+", default=[1, 64, 1024, 4096, 16384])
    parser.add_argument("--contacts", choices=["off", "on"], nargs="+", default=["off", "on"], help="flat-ground contacts")
    parser.add_argument("--device", default="cuda")
    parser.add_argument("--seconds", type=float, default=1.0, help="timed seconds per point")
    parser.add_argument("--flags", default="", help="bench flags of the warp-regail rows, as --flags='--fused --lanes 32'")
    parser.add_argument("--before", help="an older commit's tree, for the warp-regail-before rows")
    parser.add_argument("--commit", default=tree_commit(ROOT), help="this tree's commit (default: git, if there is a .git)")
    parser.add_argument("--before-commit", default="unknown", help="the --before tree's commit")
    parser.add_argument("--timeout", type=float, default=240.0, help="seconds per subprocess (one engine, one contact setting)")
    parser.add_argument("--budget", type=float, default=420.0, help="seconds for all subprocesses together")
    parser.add_argument("--merge", nargs="+", default=[], help="earlier results files (same card) to fold in")
    parser.add_argument("--out", help="results file (default bench/results/<date>-<device>.json)")
    args = parser.parse_args()

    deadline = time.perf_counter() + args.budget
    rows = {}  # (engine, envs, contacts) -> row; later runs replace earlier ones
    add = lambda new: rows.update({(row["engine"], row["envs"], row["contacts"]): row for row in new})
    for path in args.merge:
        with open(path) as f:
            add(json.load(f))
    for engine in args.engines:
        if engine == "warp-regail-before" and not args.before:
            print("warp-regail-before: skipped, no --before tree given")
            continue
        if engine == "mujoco_warp":
            try:
                import mujoco_warp  # noqa: F401 (only whether it imports)
            except ImportError as error:
                print(f"mujoco_warp: skipped, not importable ({error})")
                continue
        for contacts in (setting == "on" for setting in args.contacts):
            timeout = min(args.timeout, deadline - time.perf_counter())
            if timeout <= 0:
                print(f"{engine}, contacts {contacts}: skipped, --budget {args.budget:.0f} s spent")
                continue
            if engine == "mujoco_warp":
                add(mujoco_warp_rows(args.commit, args.envs, contacts, args, timeout))
            elif engine == "warp-regail":
                add(our_rows(engine, ROOT, args.commit, args.envs, contacts, args, timeout))
            else:
                add(our_rows(engine, os.path.abspath(args.before), args.before_commit, args.envs, contacts, args, timeout))
    if not rows:
        sys.exit("no results")
    rows = with_ratios(list(rows.values()))

    device = re.sub(r"[^a-z0-9]+", "-", rows[0]["device_name"].lower()).strip("-")
    path = args.out or os.path.join(ROOT, "bench", "results", f"{datetime.date.today().isoformat()}-{device}.json")
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, "w") as f:
        json.dump(rows, f, indent=1)
    if os.environ.get("OUT"):
        shutil.copy(path, os.environ["OUT"])
    print(f"wrote {path}; substeps/s (MuJoCo Warp: physics steps/s), {rows[0]['device_name']}")
    print(table(rows))


if __name__ == "__main__":
    main()
