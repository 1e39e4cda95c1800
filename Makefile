# surveyor: every target installs what it needs, so each works alone on a fresh clone.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
DATA   ?= ../shared/data

.PHONY: install demo test lint format bench bench-info bench-slam2d bench-odometry bench-fusion \
	bench-sensors bench-filters bench-localization bench-localize-logs bench-localize-sim bench-fuzz \
	bench-long-run bench-planners bench-navigation bench-baselines bench-map-measure \
	bench-map-compare bench-lidar-imu bench-robustness bench-carmen-reference bench-multi-trajectory \
	bench-lidar-odometry bench-octree bench-ground-removal bench-map3d clean

install: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[dev,three_d]'
	touch $@

demo: install
	$(PY) -m surveyor.cli.demo --out demo_out

test: install
	$(PY) -m ruff check src tests benchmarks
	$(PY) -m ruff format --check src tests benchmarks
	$(PY) -m pytest -n 2 --dist loadfile

lint: install
	$(PY) -m ruff check src tests benchmarks

format: install
	$(PY) -m ruff format src tests benchmarks
	$(PY) -m ruff check --fix src tests benchmarks

bench: bench-info bench-slam2d bench-odometry bench-fusion bench-sensors bench-filters \
	bench-localization bench-localize-logs bench-localize-sim bench-fuzz bench-long-run \
	bench-planners bench-navigation bench-baselines bench-map-measure bench-map-compare \
	bench-lidar-imu bench-robustness bench-carmen-reference bench-multi-trajectory \
	bench-lidar-odometry bench-octree bench-ground-removal bench-map3d

bench-info: install
	$(PY) benchmarks/bench_info.py --data $(DATA)

bench-slam2d: install
	$(PY) benchmarks/bench_slam2d.py --data $(DATA)

bench-odometry: install
	$(PY) benchmarks/bench_odometry.py --data $(DATA)

bench-fusion: install
	$(PY) benchmarks/bench_fusion.py --data $(DATA)

bench-sensors: install
	$(PY) benchmarks/bench_sensors.py --data $(DATA)

bench-filters: install
	$(PY) benchmarks/bench_filters.py --data $(DATA)

bench-localization: install
	$(PY) benchmarks/bench_localization.py

bench-localize-sim: install
	$(PY) benchmarks/bench_localize_sim.py

bench-localize-logs: install
	$(PY) benchmarks/bench_localize_logs.py --data $(DATA)

bench-fuzz: install
	$(PY) benchmarks/bench_fuzz.py

bench-long-run: install
	$(PY) benchmarks/bench_long_run.py

bench-planners: install
	$(PY) benchmarks/bench_planners.py

bench-navigation: install
	$(PY) benchmarks/bench_navigation.py --data $(DATA)

bench-map-compare: install
	$(PY) benchmarks/bench_map_compare.py --data $(DATA)

bench-lidar-imu: install
	$(PY) benchmarks/bench_lidar_imu.py

bench-map-measure: install
	$(PY) benchmarks/bench_map_measure.py --data $(DATA)

bench-baselines: install
	$(PY) benchmarks/bench_baselines.py --data $(DATA)

bench-multi-trajectory: install
	$(PY) benchmarks/bench_multi_trajectory.py --data $(DATA)

bench-robustness: install
	$(PY) benchmarks/bench_robustness.py --data $(DATA)

# needs bench-robustness's outputs
bench-carmen-reference: install
	$(PY) benchmarks/bench_carmen_reference.py --data $(DATA)

bench-lidar-odometry: install
	$(PY) benchmarks/bench_lidar_odometry.py --data $(DATA)

bench-octree: install
	$(PY) benchmarks/bench_octree.py --data $(DATA)

bench-ground-removal: install
	$(PY) benchmarks/bench_ground_removal.py

bench-map3d: install
	$(PY) benchmarks/bench_map3d.py --data $(DATA)

clean:
	rm -rf $(VENV) demo_out .pytest_cache .ruff_cache
