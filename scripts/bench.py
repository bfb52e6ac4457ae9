"""Speed benchmarks of TactilePose; writes a JSON file that the README quotes.

    MUJOCO_GL=egl python scripts/bench.py --out bench_results.json [--sections env,tiqf]

Sections (each a module beside this script; targets from the issues):
  env     physical touches/s on one core with the bunny (>= 500/s), 640x480 frames/s (>= 30)
  arm     TactilePoseArm-v0 touches/s on one core, kinematic approach, reachable candidate rays
          (>= 200/s), and the share of IK, path check and guarded move in a step
  tiqf    TIQF update at 5/15/30 points (<= 2 ms), lookahead of 1000 candidates (<= 2 ms),
          and trimesh ICP on the same points, time and ADI side by side
  agents  decision with 1000 candidates after 30 touches (<= 5 ms), every agent
  table   the paper table, 5 criteria x 6 runs x 30 touches, 2 workers, no video (<= 60 s)
  belief  mi's decision time over candidates x planning hypotheses (<= 20 ms at 500), its
          update over K, and every agent's rotation NEES at touches 10/15/20 (3 = consistent)
  soak    10^4 touches in one episode: resident memory growth after a warm-up (flat), MuJoCo
          warnings (0), largest contact distance to the true surface, bit-identical seeded replay
These are wall-clock numbers on a shared machine: the JSON records the machine and its load.
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]  # outputs default under the repository

os.environ.setdefault("MUJOCO_GL", "egl")
sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from tqdm import tqdm  # noqa: E402

from agents.harness import provenance  # noqa: E402
from agents.harness.cli import Parser  # noqa: E402

SECTIONS = ("env", "arm", "tiqf", "agents", "table", "belief", "soak")


def _section(name: str) -> dict:
    if name == "env":
        import _bench_env

        return _bench_env.run()
    if name == "arm":
        import _bench_arm

        return _bench_arm.run()
    if name == "tiqf":
        import _bench_tiqf

        return _bench_tiqf.run(np.random.default_rng(0))
    if name == "agents":
        import _bench_agents

        return _bench_agents.decision()
    if name == "soak":
        import _bench_soak

        return _bench_soak.run()
    if name == "belief":
        import _bench_belief

        return _bench_belief.run()
    import _bench_agents

    return _bench_agents.paper_table()


def machine() -> dict:
    """What the numbers ran on (:func:`agents.harness.provenance.machine`), load and date."""
    return provenance.machine() | {
        "load_average_1min_at_start": os.getloadavg()[0],
        "date": time.strftime("%Y-%m-%d"),
    }


def main(argv: list[str] | None = None) -> None:
    p = Parser(prog="bench.py", description=__doc__)
    p.add_argument("--out", type=Path, default=ROOT / "bench_results.json", help="results JSON")
    p.add_argument("--sections", default=",".join(SECTIONS), help="comma-separated sections")
    args = p.parse_args(argv)
    names = [s.strip() for s in args.sections.split(",") if s.strip()]
    bad = [s for s in names if s not in SECTIONS]
    if bad:
        p.error(f"unknown sections {bad}; expected a subset of {list(SECTIONS)}")
    results = {"machine": machine()}
    for name in tqdm(names, desc="bench", unit="section"):
        start = time.perf_counter()
        results[name] = _section(name)
        results[name]["section_wall_s"] = time.perf_counter() - start
    args.out.write_text(json.dumps(results, indent=2) + "\n")
    print(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
