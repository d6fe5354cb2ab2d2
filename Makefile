# Two commands from a fresh clone: `make demo` and `make test`.
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
OUT ?= out

.PHONY: demo test bench proof venv clean

$(STAMP): pyproject.toml
	python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	$(VENV)/bin/rerun analytics disable >/dev/null 2>&1 || true
	touch $(STAMP)

venv: $(STAMP)

demo: $(STAMP)
	$(PY) -m trackreplay demo -o $(OUT)

# Two workers, a file each at a time: most files use one core, the diagnosis cases two.
test: $(STAMP)
	$(PY) -m pytest -q -m "not proof" -n 2 --dist loadfile

bench: $(STAMP)
	$(PY) -m trackreplay bench

proof: $(STAMP)
	$(PY) -m pytest -q -m proof

clean:
	rm -rf $(VENV) .cache $(OUT)
