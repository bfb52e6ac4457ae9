# TactilePose: `make demo` runs the paper's experiment, `make test` runs the test suite.
PY      ?= python3
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed
export MUJOCO_GL ?= egl

.PHONY: demo test test-fast fuzz objects tasks ycb arm arm-free paper lint format bench assets readme clean

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e ".[dev,ray,ycb,arm]"
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/python scripts/rollouts.py --out runs/demo --overwrite --video-criteria mi,mi_random,kl,random

objects: $(STAMP)
	$(BIN)/python scripts/rollouts.py --object bunny,bottle,block,bracket --runs 30 --touches 20 \
		--task standard --videos 0 --seed 0 --out docs/objects30 --overwrite

# The wider tasks (fewer agents): the wide and global localization tables.
tasks: $(STAMP)
	for t in wide global; do $(BIN)/python scripts/rollouts.py --task $$t \
		--criteria prior,kl,random,mi,mi_random --object bunny,bottle,block,bracket --runs 30 \
		--touches 20 --videos 0 --seed 0 --out docs/tasks30/$$t --overwrite || exit 1; done

# The ten YCB-Slide objects (the 'ycb' extra) on the standard task.
ycb: $(STAMP)
	$(BIN)/python scripts/rollouts.py --object ycb-slide --task standard \
		--criteria prior,random,mi,mi_random --runs 30 --touches 15 --videos 0 --seed 0 \
		--out docs/ycb_slide --overwrite

# The same objects on the arm (TactilePoseArm-v0, the 'arm' extra) and the table task.
arm: $(STAMP)
	$(BIN)/python scripts/rollouts.py --env TactilePoseArm-v0 --object ycb-slide --task table \
		--criteria prior,random,mi,mi_random --runs 30 --touches 15 --videos 0 --seed 0 \
		--out docs/arm_table --overwrite

# The same runs with a free object (touches may push it; the same seeds as docs/arm_table).
arm-free: $(STAMP)
	$(BIN)/python scripts/rollouts.py --env TactilePoseArm-v0 --object ycb-slide --task table \
		--criteria prior,random,mi,mi_random --runs 30 --touches 15 --videos 0 --seed 0 \
		--object-dynamics free --out docs/arm_table_free --overwrite

paper: $(STAMP)
	$(BIN)/python scripts/rollouts.py \
		--criteria prior,kl,renyi,fisher,bhattacharyya,wasserstein,eig,random \
		--preset paper --task paper --runs 30 --touches 20 --videos 0 --seed 0 --out docs/paper30 --overwrite

test: $(STAMP)
	$(BIN)/python -m pytest -q

test-fast: $(STAMP)
	$(BIN)/python -m pytest -q -m "not slow" -n auto

fuzz: $(STAMP)
	$(BIN)/python scripts/fuzz.py --cases 10000 --seed 0

lint: $(STAMP)
	$(BIN)/ruff check . && $(BIN)/ruff format --check .

format: $(STAMP)
	$(BIN)/ruff format . && $(BIN)/ruff check --fix .

readme: $(STAMP)
	$(BIN)/python scripts/update_readme.py runs/demo

bench: $(STAMP)
	$(BIN)/python scripts/bench.py --out bench_results.json

assets: $(STAMP)
	$(BIN)/python scripts/build_assets.py bunny --out assets

clean:
	rm -rf $(VENV) runs .pytest_cache build *.egg-info
