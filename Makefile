PY ?= python3.11
VENV := .venv
STAMP := $(VENV)/.installed

.PHONY: venv match test bench clean

venv: $(STAMP)

$(STAMP): pyproject.toml
	@command -v $(PY) >/dev/null 2>&1 || { echo "error: $(PY) not found (Python 3.11 or newer is needed; set PY=...)"; exit 1; }
	test -x $(VENV)/bin/python || $(PY) -m venv $(VENV)
	$(VENV)/bin/python -m pip install -q --upgrade pip
	$(VENV)/bin/python -m pip install -q -e '.[test]'
	touch $(STAMP)

match: venv
	$(VENV)/bin/spl match $(ARGS)

test: venv
	$(VENV)/bin/python -m pytest -q $(ARGS)

bench: venv
	$(VENV)/bin/spl bench all

clean:
	rm -rf $(VENV) runs
