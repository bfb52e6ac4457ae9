"""scripts/update_readme.py: the README demo block is replaced from a run folder."""

import importlib.util
import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("update_readme", ROOT / "scripts/update_readme.py")
update_readme = importlib.util.module_from_spec(spec)
spec.loader.exec_module(update_readme)


def test_replace_block_is_idempotent_and_keeps_the_rest():
    readme = f"# T\nintro\n{update_readme.BEGIN}\nold\n{update_readme.END}\noutro\n"
    once = update_readme.replace_block(readme, "new table")
    assert "old" not in once and "new table" in once
    assert once.startswith("# T\nintro\n") and once.endswith("outro\n")
    assert update_readme.replace_block(once, "new table") == once


def test_missing_markers_raise():
    with pytest.raises(ValueError, match="markers"):
        update_readme.replace_block("# no markers\n", "x")


def test_results_block_demotes_headings_and_links_plots(tmp_path):
    (tmp_path / "summary.md").write_text("# Rollout summary\n\n## ADI\n| a |\n")
    (tmp_path / "config.json").write_text(
        json.dumps({"machine": {"cpu_count": 2}, "git": {"revision": "abc"}, "wall_s": 3.0})
    )
    block = update_readme.results_block(tmp_path, "docs/demo")
    assert "### Rollout summary" in block and "#### ADI" in block
    assert "![errors_vs_touches.png](docs/demo/errors_vs_touches.png)" in block
    assert "2 CPUs" in block and "git abc" in block
