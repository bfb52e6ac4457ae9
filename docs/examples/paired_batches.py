"""Did a change help? Two batches of the same seeds, compared run by run.

    python docs/examples/paired_batches.py OLD NEW --criterion mi --touch 20

OLD and NEW are batch folders (``results.csv`` and ``config.json``, one object each) or folders
of such batches, matched by name (``docs/tasks30/global`` holds one per object). Run r of a
batch is the same true pose, prior and noise in both when both were made with the same
``--seed``; every run's seed is checked. For each object, by that batch's success metric
(``config.json``'s ``success_metric``: ADD, or ADD-S for a symmetric object), of ``--criterion``:

* success at ``--touch`` (M < 1 cm), old → new, and the runs won and lost;
* touches until M stays below 1 cm, means (a run that never does counts as T + 1), with the
  two-sided Wilcoxon signed-rank p of the paired differences (NaN with fewer than six that are
  not zero);

and over all objects the runs won and lost with a two-sided sign test, and the pooled Wilcoxon p.
This is how the README's "paired against the same runs before" numbers are made: a change to an
agent, its tables regenerated, compared with the committed ones (``git worktree`` or ``git
archive`` of the commit before gives the old folder).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
from scipy.stats import binomtest

from agents.harness.cli import Parser
from agents.harness.comparison import paired_test, touches_to_stay
from agents.harness.results import SUCCESS_ADI_M, load_results, success_column

VIEW_ONLY = ("max_episode_steps", "render_mode", "width", "height", "camera")
"""``env_kwargs`` that do not change an episode's touches (the length is checked by ``--touch``)."""


def batches(folder: Path) -> dict[str, Path]:
    """Object name -> batch folder: ``folder`` itself if it holds a ``results.csv``, else its
    subfolders that do; ValueError if there are none."""
    folder = Path(folder)
    if (folder / "results.csv").is_file():
        return {folder.name: folder}
    found = {p.parent.name: p.parent for p in sorted(folder.glob("*/results.csv"))}
    if not found:
        raise ValueError(f"{folder}: no results.csv in it or in its subfolders")
    return found


def episode_settings(config: dict) -> dict:
    """What fixes a batch's episodes besides its seeds, from its ``config.json`` (``config``):
    the task, the env's settings (less :data:`VIEW_ONLY`) and the object's mesh hash."""
    env = {k: v for k, v in config.get("env_kwargs", {}).items() if k not in VIEW_ONLY}
    return {"task": config.get("task"), "env": env, "object": config.get("object_sha256")}


def _runs(batch: Path, criterion: str, touch: int):
    """(R,) seeds, (R,) success at ``touch``, (R,) touches to stay (T + 1 = never) and
    :func:`episode_settings`."""
    config = json.loads((batch / "config.json").read_text())
    res = load_results(batch / "results.csv")
    if criterion not in res.criteria:
        raise ValueError(f"{batch}: no criterion {criterion!r} (it has {res.criteria})")
    column = success_column(config.get("success_metric", "add"))
    last = res.at(criterion, column, touch)  # ValueError: no such touch
    upto = res.touches <= touch
    stay = touches_to_stay(res.data[criterion][column][:, upto], res.touches[upto], SUCCESS_ADI_M)
    stay = np.where(np.isfinite(stay), stay, touch + 1)  # never: T + 1, as the summaries count
    return res.seeds[criterion], last < SUCCESS_ADI_M, stay, episode_settings(config)


def compare(
    old: Path, new: Path, criterion: str = "mi", touch: int = 15, new_criterion: str | None = None
) -> dict:
    """Per object (the names in both) and pooled: success old / new (fractions), runs won /
    lost, mean touches to stay old / new and the Wilcoxon p; the sign test p when pooled.
    ``new_criterion``: the agent of ``new`` compared with ``criterion`` of ``old`` (default the
    same; two agents of one batch: ``old`` = ``new``). ValueError when the two batches of an
    object are not the same runs (seeds, or :func:`episode_settings`), or share no object."""
    old_b, new_b = batches(old), batches(new)
    names = [n for n in old_b if n in new_b]
    if not names:
        raise ValueError(f"{old} and {new} share no object ({sorted(old_b)} vs {sorted(new_b)})")
    rows, pooled = {}, {"won": 0, "lost": 0, "old": [], "new": []}
    for name in names:
        seeds_a, ok_a, stay_a, settings_a = _runs(old_b[name], criterion, touch)
        seeds_b, ok_b, stay_b, settings_b = _runs(new_b[name], new_criterion or criterion, touch)
        if not np.array_equal(seeds_a, seeds_b):
            raise ValueError(f"{name}: the two batches are not the same runs (their seeds differ)")
        if settings_a != settings_b:
            differ = sorted(k for k in settings_a if settings_a[k] != settings_b.get(k))
            raise ValueError(f"{name}: the two batches are not the same episodes ({differ} differ)")
        won, lost = int((ok_b & ~ok_a).sum()), int((ok_a & ~ok_b).sum())
        rows[name] = {
            "runs": len(ok_a),
            "success": (float(ok_a.mean()), float(ok_b.mean())),
            "won": won,
            "lost": lost,
            "stay": (float(stay_a.mean()), float(stay_b.mean())),
            "p_stay": paired_test(stay_b, stay_a)[1],
        }
        pooled["won"] += won
        pooled["lost"] += lost
        pooled["old"].append(stay_a)
        pooled["new"].append(stay_b)
    a, b = np.concatenate(pooled["old"]), np.concatenate(pooled["new"])
    changed = pooled["won"] + pooled["lost"]
    sign_p = binomtest(pooled["won"], changed).pvalue if changed else float("nan")
    total = {"won": pooled["won"], "lost": pooled["lost"], "p_sign": float(sign_p)}
    total |= {"stay": (float(a.mean()), float(b.mean())), "p_stay": paired_test(b, a)[1]}
    return {"objects": rows, "pooled": total}


def report(result: dict, touch: int) -> list[str]:
    """The lines :func:`main` prints."""
    lines = []
    for name, r in result["objects"].items():
        lines.append(
            f"{name}: success@{touch} {100 * r['success'][0]:.1f} -> {100 * r['success'][1]:.1f} %"
            f" (+{r['won']} / -{r['lost']} of {r['runs']}), touches to stay"
            f" {r['stay'][0]:.2f} -> {r['stay'][1]:.2f} (Wilcoxon p = {r['p_stay']:.3g})"
        )
    t = result["pooled"]
    lines.append(
        f"pooled: +{t['won']} / -{t['lost']} runs (sign test p = {t['p_sign']:.3g}), touches to"
        f" stay {t['stay'][0]:.2f} -> {t['stay'][1]:.2f} (Wilcoxon p = {t['p_stay']:.3g})"
    )
    return lines


def main(argv: list[str] | None = None) -> int:
    p = Parser(description=__doc__)
    p.add_argument("old", type=Path, help="batch folder, or folder of batches, before")
    p.add_argument("new", type=Path, help="the same runs after")
    p.add_argument("--criterion", default="mi", help="the agent compared")
    p.add_argument("--touch", type=int, default=15, help="success at this touch")
    args = p.parse_args(argv)
    try:
        result = compare(args.old, args.new, args.criterion, args.touch)
    except ValueError as err:
        p.fail(err)  # one line, exit 2
    print("\n".join(report(result, args.touch)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
