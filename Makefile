# quadpilot: `make demo` runs the main job, `make test` runs the whole suite.
# Both create .venv and install the project into it first (needs only python3 and make); with a C compiler
# the hot pure modules are then compiled with mypyc (autopilot/native.py lists them); QUADPILOT_COMPILE=0
# keeps everything pure Python (and removes an earlier compiled build).
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp
NATIVE := $(VENV)/.native-stamp
QUADPILOT_COMPILE ?= 1
export QUADPILOT_COMPILE
# The sources of the compiled modules: a rebuild when one changes (a stale build runs as pure Python).
NATIVE_SRCS := $(shell $(PYTHON) -c "import ast; t = ast.parse(open('autopilot/native.py').read()); \
	v = [n.value for n in t.body if isinstance(n, ast.AnnAssign) and n.target.id == 'COMPILED_MODULES'][0]; \
	print(' '.join(m.replace('.', '/') + '.py' for m in ast.literal_eval(v)))")

.PHONY: demo test lint typecheck unit bench native clean

$(STAMP): pyproject.toml setup.py
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	QUADPILOT_COMPILE=0 $(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

$(NATIVE): $(STAMP) autopilot/native.py $(NATIVE_SRCS)
	find autopilot sitl -name '*.so' -delete
	@if [ "$(QUADPILOT_COMPILE)" != "0" ]; then \
		echo "compiling the hot path with mypyc (QUADPILOT_COMPILE=0 to skip)"; \
		$(BIN)/python -m pip install --quiet --no-deps -e . ; \
	fi
	$(BIN)/python -c "from autopilot import native; print(native.status().describe())"
	touch $(NATIVE)

native: $(NATIVE)

demo: $(NATIVE)
	$(BIN)/python -m groundstation demo

test: $(NATIVE) lint typecheck
	$(BIN)/python -m pytest -q -p no:cacheprovider

lint: $(STAMP)
	$(BIN)/python -m ruff check autopilot sitl groundstation tests benchmarks setup.py

typecheck: $(STAMP)
	$(BIN)/python -m mypy

unit: $(NATIVE)
	$(BIN)/python -m pytest -q tests/unit

bench: $(NATIVE)
	for f in benchmarks/bench_*.py; do echo "== $$f"; $(BIN)/python $$f || exit 1; done

clean:
	rm -rf $(VENV) build *.egg-info .mypy_cache .ruff_cache
	find autopilot sitl -name '*.so' -delete
