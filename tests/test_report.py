"""Report from a synthetic results.csv: files, tables, the generated claims paragraph, the plots."""

import csv

import numpy as np
import pytest

from agents import AGENT_NAMES as CRITERIA
from agents.harness.claims import PAPER_CRITERIA
from agents.harness.plots import _plot_labels
from agents.harness.report import summary_markdown, write_report
from agents.harness.results import checkpoints, load_results, touches_to_reach
from agents.harness.rollout import CSV_COLUMNS

DIAMETER = 0.2  # m


def synthetic_csv(
    path, criteria=CRITERIA, runs=6, touches=30, final_adi=None, spread=None, seed=0, add=None
):
    """Errors that decay exponentially from a prior error to ``final_adi[c]`` with log-normal noise.

    ``spread[c]`` scales the run-to-run noise of criterion c, ``add[c]`` the ADD over the ADI
    (default 1.3: ADD >= ADI). Returns the (criteria, runs, touches) ADI array that was written.
    """
    rng = np.random.default_rng(seed)
    final_adi = final_adi or {c: 0.004 for c in criteria}
    spread = spread or {c: 0.3 for c in criteria}
    add = {c: 1.3 for c in criteria} | (add or {})
    t = np.arange(1, touches + 1)
    adi_all = np.zeros((len(criteria), runs, touches))
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=CSV_COLUMNS)
        w.writeheader()
        for i, c in enumerate(criteria):
            for r in range(runs):
                start = 0.05 * np.exp(0.2 * rng.standard_normal())
                decay = np.where(t <= 3, 1.0, np.exp(-(t - 3) / 3.0))
                noise = np.exp(spread[c] * rng.standard_normal(touches))
                adi = (final_adi[c] + (start - final_adi[c]) * decay) * noise
                adi_all[i, r] = adi
                for k in range(touches):
                    w.writerow(
                        {
                            "criterion": c,
                            "run": r,
                            "seed": 1000 + r,
                            "touch": int(t[k]),
                            "pos_err_m": 0.8 * adi[k],
                            "rot_err_deg": 300 * adi[k],
                            "add_m": add[c] * adi[k],
                            "adi_m": adi[k],
                            "contact": 1,
                            "decide_ms": 0.0 if k < 3 else 2.0 + rng.random(),
                            "update_ms": float("nan") if k < 3 else 1.0 + rng.random(),
                            "icp_pos_err_m": 1.5 * adi[k],
                            "icp_rot_err_deg": 400 * adi[k],
                            "icp_add_m": 2.0 * adi[k],
                            "icp_adi_m": 1.5 * adi[k],
                            "rot_nees": 3.0,
                            "converged": float("nan") if c != "mi" else float(k > 5),
                        }
                    )
    return adi_all


@pytest.mark.slow
def test_report_writes_summary_and_plots(tmp_path):
    adi = synthetic_csv(tmp_path / "results.csv")
    res = write_report(tmp_path, diameter=DIAMETER)
    summary = (tmp_path / "summary.md").read_text()
    for c in ("KL", "Rényi", "Fisher", "Bhattacharyya", "Wasserstein", "EIG", "random"):
        assert f"| {c}" in summary
    assert "ICP baseline" in summary
    assert "## The paper's claims on this run" in summary
    assert summary.count("**holds**") + summary.count("**does not hold**") == 5
    # the table's ADI median at 15 touches for KL is the data's median (mm, one decimal)
    kl15 = 1000 * np.median(adi[0, :, 14])
    assert f"{kl15:.1f} [" in summary
    for name in ("errors_vs_touches.png", "adi_boxplots.png"):
        png = tmp_path / "plots" / name
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert png.stat().st_size > 20_000
    assert res.criteria == list(CRITERIA)
    assert res.data["kl"]["adi_m"].shape == (6, 30)


def test_claim_verdicts_follow_the_numbers(tmp_path):
    # KL clearly worst and over 1 cm; Rényi and Wasserstein with the lowest spread.
    final = {c: 0.004 for c in PAPER_CRITERIA} | {"kl": 0.02}
    spread = {c: 0.4 for c in PAPER_CRITERIA} | {"renyi": 0.02, "wasserstein": 0.02}
    synthetic_csv(tmp_path / "results.csv", PAPER_CRITERIA, final_adi=final, spread=spread)
    text = summary_markdown(load_results(tmp_path / "results.csv"), DIAMETER)
    lines = {ln[:2]: ln for ln in text.splitlines() if ln[:2] in ("1.", "2.", "3.", "4.", "5.")}
    assert "does not hold" in lines["1."]  # KL > 1 cm at 15 touches
    assert "**holds**" in lines["2."]
    assert "does not hold" in lines["3."]  # 16 mm spread
    assert "**holds**" in lines["4."]
    assert "does not hold" in lines["5."]  # KL is worst but not < 1 cm

    # all alike and accurate: claims 1-3 hold
    synthetic_csv(tmp_path / "results.csv", PAPER_CRITERIA, spread={c: 0.01 for c in CRITERIA})
    text = summary_markdown(load_results(tmp_path / "results.csv"), DIAMETER)
    lines = {ln[:2]: ln for ln in text.splitlines() if ln[:2] in ("1.", "2.", "3.")}
    assert all("**holds**" in ln for ln in lines.values()), lines


def test_claims_only_with_a_paper_agent(tmp_path):
    synthetic_csv(tmp_path / "results.csv", ("eig", "random"), runs=2, touches=6)
    text = summary_markdown(load_results(tmp_path / "results.csv"), DIAMETER)
    assert "claims" not in text and "not checked" not in text
    assert "| 5 touches | 6 touches |" in text
    synthetic_csv(tmp_path / "results.csv", ("kl", "random"), runs=2, touches=6)
    text = summary_markdown(load_results(tmp_path / "results.csv"), DIAMETER)
    assert "## The paper's claims on this run" in text
    assert text.count("not checked") == 3  # claims 3, 4, 5 need more paper criteria


def test_touches_to_reach_and_checkpoints():
    adi = np.array([[0.05, 0.02, 0.009, 0.011, 0.005], [0.05, 0.04, 0.03, 0.02, 0.02]])
    got = touches_to_reach(adi, np.arange(1, 6), 0.01)
    assert got[0] == 3 and np.isinf(got[1])
    assert checkpoints(30) == [5, 10, 15, 20, 30]
    assert checkpoints(12) == [5, 10, 12]
    assert checkpoints(3) == [3]


def test_bad_inputs_raise(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("criterion,run\nkl,0\n")
    with pytest.raises(ValueError, match="header"):
        load_results(bad)
    synthetic_csv(tmp_path / "results.csv", ("kl",), runs=1, touches=5)
    with pytest.raises(ValueError, match="diameter"):
        summary_markdown(load_results(tmp_path / "results.csv"), -1.0)


def test_identical_criteria_are_labelled_as_such(tmp_path):
    synthetic_csv(tmp_path / "a.csv", ("kl", "renyi"), runs=2, touches=6)
    with open(tmp_path / "a.csv") as f, open(tmp_path / "results.csv", "w") as g:
        lines = f.read().splitlines()
        kl = [ln for ln in lines[1:] if ln.startswith("kl,")]
        g.write("\n".join([lines[0], *kl, *(ln.replace("kl,", "fisher,", 1) for ln in kl)]) + "\n")
    labels = _plot_labels(load_results(tmp_path / "results.csv"))
    assert labels == {"kl": "KL", "fisher": "Fisher (= KL)"}


def test_success_is_measured_by_the_named_metric(tmp_path):
    # "flip": ADI small (a symmetric-looking overlap) but ADD 5x larger, above 1 cm
    quiet = {"random": 0.01, "mi": 0.01}
    synthetic_csv(tmp_path / "results.csv", ("random", "mi"), add={"mi": 5.0}, spread=quiet)
    res = load_results(tmp_path / "results.csv")
    task = {"name": "standard", "prior_translation_range": 0.05, "tip_radius": 0.004}
    text = summary_markdown(res, DIAMETER, success_metric="add", task=task)
    first = text.split("\n\n")[1]
    assert "Task `standard`: prior_translation_range = 0.05, tip_radius = 0.004." in first
    assert "ADD < 1 cm" in first
    answer = text.split("## Does choosing touches pay off?")[1].split("## ADD")[0]
    assert "| success@15 (ADD < 1 cm) [95 % CI] |" in answer and "touches to ADD < 1 cm" in answer
    assert "| MI (belief) | 6 | 31.0 / > 30 (6 never) |" in answer  # ADD 20 mm: never below
    stats = text.split("## Success, touches needed")[1]
    assert "success@15 (ADI < 1 cm, the seed's metric)" in stats
    mi_row = next(ln for ln in stats.splitlines() if ln.startswith("| MI (belief)"))
    assert mi_row.split(" | ")[2:4] == ["0 %", "100 %"]  # by ADD, then by the seed's ADI
    for section in ("## ADD", "## ADI (ADD-S)", "## Rotation error", "modulo the object's symm"):
        assert section in text
    by_adi = summary_markdown(res, DIAMETER, success_metric="adi")
    assert "| success@15 (ADI < 1 cm) |" in by_adi and "the seed's metric" not in by_adi
    assert "Task: not recorded." in by_adi
    for bad in ("ADD", "rot", None):
        with pytest.raises(ValueError, match="success_metric"):
            summary_markdown(res, DIAMETER, success_metric=bad)
    with pytest.raises(ValueError, match="success_metric"):
        write_report(tmp_path, DIAMETER, success_metric="add-s")
    with pytest.raises(ValueError, match="task"):
        summary_markdown(res, DIAMETER, task="standard")


def _icp_lines(text):
    return [ln for ln in text.splitlines() if ln.startswith("| ICP on ")]


def test_icp_baseline_is_per_agent_not_pooled(tmp_path):
    synthetic_csv(tmp_path / "both.csv", ("kl", "random"), runs=4, touches=8)
    lines = (tmp_path / "both.csv").read_text().splitlines()
    kl_only = [ln for ln in lines if not ln.startswith("random,")]
    (tmp_path / "results.csv").write_text("\n".join(kl_only) + "\n")
    alone = _icp_lines(summary_markdown(load_results(tmp_path / "results.csv"), DIAMETER))
    (tmp_path / "results.csv").write_text("\n".join(lines) + "\n")
    both = _icp_lines(summary_markdown(load_results(tmp_path / "results.csv"), DIAMETER))
    kl = [ln for ln in both if ln.startswith("| ICP on KL's touches")]
    assert len(kl) == 2 and kl == alone  # success-metric and rotation tables, unchanged by random
    assert len([ln for ln in both if "random's touches" in ln]) == 2


def test_prior_row_sorts_first_and_is_explained(tmp_path):
    synthetic_csv(tmp_path / "results.csv", ("mi", "prior", "random"), runs=6, touches=12)
    res = load_results(tmp_path / "results.csv")
    assert res.criteria[0] == "prior"
    text = summary_markdown(res, DIAMETER)
    assert "| prior (no touch) | 6 |" in text and "what touching adds" in text
    tests = text.split("Paired tests of `mi`")[1]
    assert "| prior (no touch) |" in tests and "ADD@10: median difference" in tests
    assert "claims" not in text


def test_old_header_without_icp_add_fails(tmp_path):
    synthetic_csv(tmp_path / "new.csv", ("kl",), runs=1, touches=3)
    rows = [ln.split(",") for ln in (tmp_path / "new.csv").read_text().splitlines()]
    drop = rows[0].index("icp_add_m")
    old = "\n".join(",".join(r[:drop] + r[drop + 1 :]) for r in rows) + "\n"
    (tmp_path / "results.csv").write_text(old)
    with pytest.raises(ValueError, match="header"):
        load_results(tmp_path / "results.csv")


def test_plot_families_group_the_gain_criteria_and_highlight_the_rest():
    from agents import GAIN_CRITERIA
    from agents.harness.plots import _colors, _icp_reference

    criteria = ["prior", *GAIN_CRITERIA, "random", "mi", "mi_random", "mine:Agent"]
    colors = _colors(criteria)
    for c in GAIN_CRITERIA:  # one family: shades of blue
        r, g, b, _ = colors[c]
        assert b > r and b >= g
    assert colors["mi"][:3] == (0.0, 0.0, 0.0) and len(set(colors.values())) == len(criteria)
    assert _icp_reference(criteria) == "mi" and _icp_reference(["kl", "random"]) == "random"
