PY ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
STAMP := $(VENV)/.installed

.PHONY: venv match test bench clean

venv: $(STAMP)

$(STAMP): pyproject.toml
	@test -n "$(PY)" || { echo "error: no python3.11 or python3 found (Python 3.11 or newer is needed; set PY=...)"; exit 1; }
	@$(PY) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else 1)' || { echo "error: $(PY) is older than Python 3.11"; exit 1; }
	test -x $(VENV)/bin/python || $(PY) -m venv $(VENV)
	$(VENV)/bin/python -m pip install -q --upgrade pip
	$(VENV)/bin/python -m pip install -q -e '.[test]'
	touch $(STAMP)

# the full stack (vision, UKF, kick engine, team messages), two short halves: a few minutes here;
# both teams play the report's section-7 soccer (`spl match` alone plays the baseline, `basic`)
MATCH_ARGS ?= --half-seconds 30 --behaviour soccer

match: venv
	$(VENV)/bin/spl match $(MATCH_ARGS) $(ARGS)

test: venv
	$(VENV)/bin/python -m pytest -q $(ARGS)

bench: venv
	$(VENV)/bin/spl bench all

clean:
	rm -rf $(VENV) runs
