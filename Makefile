# Two commands for a newcomer:  `make demo`  and  `make test`.
# Each creates the virtual environment .venv (and installs semmap into it) if missing.
PYTHON ?= python3
VENV   ?= .venv
BIN     = $(VENV)/bin
STAMP   = $(VENV)/.semmap-installed
VISION  = $(VENV)/.semmap-vision-installed
DOCS    = $(VENV)/.semmap-docs-installed
MUTATION = $(VENV)/.semmap-mutation-installed

.PHONY: demo test bench kernels reproduce mutation docs docs-serve clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev,app]'
	touch $(STAMP)

# torch/torchvision (the vision extra) for the recognizer tests. pip takes them from
# the wheel sources it is configured with: on the project's machines a local folder
# of CPU wheels (PIP_FIND_LINKS); elsewhere PyPI, a download of 1-3 GB on Linux
# (CUDA builds). For the CPU builds (about 200 MB) install them first:
#   .venv/bin/pip install torch torchvision --index-url https://download.pytorch.org/whl/cpu
# (see docs/install.md). The docs extra: mkdocs, for the test that builds the site.
$(VISION): $(STAMP)
	$(BIN)/python -m pip install --quiet -e '.[dev,vision,onnx,openvino,sklearn,river,app,docs]'
	touch $(VISION)

$(DOCS): $(STAMP)
	$(BIN)/python -m pip install --quiet -e '.[docs]'
	touch $(DOCS)

$(MUTATION): $(STAMP)
	$(BIN)/python -m pip install --quiet -e '.[mutation]'
	touch $(MUTATION)

# The demo's first kernel call starts compiling the kernels ahead of time in the
# background (the demo itself runs on numba's JIT meanwhile); the demo over, make
# waits for that compile, so that every command after it starts without numba.
demo: $(STAMP)
	$(BIN)/semmap demo
	@$(BIN)/semmap compile --wait || true

# The kernels compiled ahead of time (`semmap compile`): every process then starts
# without numba. A few minutes, once per version of the kernels' sources (the first
# process without them starts the same compile in the background); nothing when
# they are up to date, and a wait when a compile started in the background runs.
kernels: $(STAMP)
	$(BIN)/semmap compile

# the import contracts of docs/architecture.md first (a second, no more), then every test
test: $(VISION) kernels
	$(BIN)/lint-imports
	$(BIN)/python -m pytest

bench: $(STAMP) kernels
	$(BIN)/python benchmarks/bench.py

# Mutation testing of the core modules (not part of `make test`: minutes to hours a
# module on 2 shared cores): for each configuration of mutation/ (metrics,
# place_clustering, naming, topological_map, questions, persistence, mapper), cosmic-ray
# changes the module one operator or constant at a time, in copies under out/mutation/,
# and runs its tests against each mutant; prints killed / timeout / survived
# (docs/testing.md). MUTATION_JOBS=1 for one worker; MUTATION_SAMPLE=200 tests a
# seeded random sample of 200 mutants a module and gives the score's interval.
mutation: $(MUTATION)
	$(BIN)/python mutation/run.py $(if $(MUTATION_SAMPLE),--sample $(MUTATION_SAMPLE))

reproduce: $(STAMP)
	$(BIN)/semmap reproduce all --out out/reproduce

# The documentation site into site/ (--strict: a broken link or reference fails).
docs: $(DOCS)
	$(BIN)/python -m mkdocs build --strict

# The site on http://127.0.0.1:8000, rebuilt on every edit (Ctrl-C stops it).
docs-serve: $(DOCS)
	$(BIN)/python -m mkdocs serve --dev-addr 127.0.0.1:8000

clean:
	rm -rf $(VENV) out site .pytest_cache
