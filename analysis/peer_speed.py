#!/usr/bin/env python3
"""The planner against CasADi + IPOPT on the same captured replans, side by side in one run.

For each problem of a file of `capture_replans` JSON lines (e.g. tests/data/replan_problems.jsonl),
in turn: the project's planner (`solve_replans`, with the `[flight.replan.planner]` table of a
campaign as its settings), then `peer_replan.py`'s independent solve (the same 12-state model on
15 x 6 Legendre-Gauss points, IPOPT with exact sparse derivatives, warm-started from the
problem's own guess, the campaign's path margins). Interleaving the two puts them under the
same load of the machine, whose wall times drift by tens of per cent over minutes.

    python3 -m venv V && V/bin/pip install casadi numpy
    cargo build --release -p reentry --example solve_replans
    V/bin/python analysis/peer_speed.py tests/data/replan_problems.jsonl --campaign campaigns/dispersion.toml

Prints one JSON object per problem (both wall times, both outcomes, the ratio) and a summary
line: the medians of both wall times and of the per-problem ratio, its smallest value.
"""
import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import tomllib

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import peer_replan  # noqa: E402

# peer_replan.py's own defaults for what a campaign's planner table does not name: the window
# in which the path limits are elastic (s), the price of an excess in it, the moment weight.
RECOVERY_S, RECOVERY_WEIGHT, MOMENT_WEIGHT = 60.0, 10.0, 1e-3

OURS = re.compile(r":\s+(\w+)\s+(\d+) it\s+([0-9.]+) s\s+miss\s+([0-9.]+) m")


def planner_keys(campaign):
    """The campaign's `[flight.replan.planner]` table as TOML lines for solve_replans."""
    with open(campaign, "rb") as f:
        table = tomllib.load(f).get("flight", {}).get("replan", {}).get("planner", {})
    lines = []
    for k, v in table.items():
        if isinstance(v, str):
            lines.append(f'{k} = "{v}"')
        elif isinstance(v, bool):
            lines.append(f"{k} = {'true' if v else 'false'}")
        elif isinstance(v, (int, float)):
            lines.append(f"{k} = {v!r}")
        else:
            sys.exit(f"peer_speed: {campaign}: planner key {k} is not a number, string or boolean")
    return table, "\n".join(lines)


def ours(binary, line, keys):
    """One problem through solve_replans: (status, SCP iterations, wall s, miss m)."""
    with tempfile.NamedTemporaryFile("w", suffix=".jsonl", delete=False) as f:
        f.write(line)
        path = f.name
    try:
        out = subprocess.run([binary, path, keys], capture_output=True, text=True, check=False)
    finally:
        os.unlink(path)
    for l in out.stdout.splitlines() + out.stderr.splitlines():
        m = OURS.search(l)
        if m and l.startswith("run "):
            return m.group(1), int(m.group(2)), float(m.group(3)), float(m.group(4))
    sys.exit(f"peer_speed: {binary} printed no result line:\n{out.stdout}{out.stderr}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("file", help="JSON lines of capture_replans")
    ap.add_argument("--campaign", default="campaigns/dispersion.toml",
                    help="campaign whose [flight.replan.planner] the planner uses")
    ap.add_argument("--solve-replans", default="target/release/examples/solve_replans",
                    help="the solve_replans example binary")
    ap.add_argument("--every", type=int, default=1, help="take every k-th problem of the file")
    a = ap.parse_args()
    if not 1 <= a.every <= 1000:
        sys.exit("peer_speed: --every must lie within 1..1000")
    if not os.access(a.solve_replans, os.X_OK):
        sys.exit(f"peer_speed: {a.solve_replans} is not an executable (cargo build --release -p reentry --example solve_replans)")
    table, keys = planner_keys(a.campaign)
    heat = float(table.get("heat_rate_margin", 0.0))
    q = float(table.get("dynamic_pressure_margin", 0.0))
    ratios, t_ours, t_peer = [], [], []
    with open(a.file) as f:
        lines = [l for l in f if l.strip()]
    for k, line in enumerate(lines):
        if k % a.every:
            continue
        try:
            rec = json.loads(line)
        except json.JSONDecodeError as e:
            sys.exit(f"peer_speed: {a.file}:{k + 1}: not a JSON line ({e})")
        status, its, wall, miss = ours(a.solve_replans, line, keys)
        peer = peer_replan.solve(rec, 15, 6, heat, q, RECOVERY_S, RECOVERY_WEIGHT, MOMENT_WEIGHT,
                                 None, None)
        ratio = peer["wall_s"] / max(wall, 1e-3)
        ratios.append(ratio)
        t_ours.append(wall)
        t_peer.append(peer["wall_s"])
        print(json.dumps({
            "run_id": rec.get("run_id"), "replan": rec.get("replan"),
            "planner": {"status": status, "iterations": its, "wall_s": wall, "miss_m": miss},
            "ipopt": {"status": peer["ipopt_status"], "iterations": peer["iterations"],
                      "wall_s": peer["wall_s"], "miss_m": peer["miss_m"]},
            "ratio": round(ratio, 1),
        }), flush=True)
    if not ratios:
        sys.exit("peer_speed: no problem in the file")
    print(f"{len(ratios)} problems: planner median {statistics.median(t_ours):.3f} s, "
          f"IPOPT median {statistics.median(t_peer):.2f} s; IPOPT/planner per problem: "
          f"median {statistics.median(ratios):.1f}x, smallest {min(ratios):.1f}x")


if __name__ == "__main__":
    main()
