# The suite's commands. Each sets up what is missing first (.venv, colcon build).
.PHONY: run docs study test bench lint setup clean

run:    ## the main job: plan, impact, record, reproduce the paper's figures (into results/)
	@scripts/in-env python -m impact_bringup.job $(ARGS)

docs:   ## the main job, then refresh the committed docs/ (results.md, figures, the GIF)
	@scripts/in-env python -m impact_bringup.job --docs docs $(ARGS)

study:  ## impact maps: plan and simulate at every point of a surface (python -m impact_bringup.study --help)
	@scripts/in-env python -m impact_bringup.study $(ARGS)

test:   ## the whole test suite (parallel phase, then the timing-sensitive tests alone)
	@scripts/in-env python scripts/run_tests.py $(PYTEST_ARGS)

bench:  ## the benchmark suite (prints a table, writes bench-results/*.json)
	@scripts/in-env python bench/run.py $(ARGS)

lint:
	@scripts/in-env ruff check .

setup:
	@scripts/setup.sh

clean:
	rm -rf build install log
