# The two commands of the book: `make book` and `make test`.
#
# The interpreter: PYTHON=... if given, else the newest of python3.13, python3.12, python3.11 on
# the PATH that really runs (a pyenv shim for a version that is not selected does not) and is
# one of those versions.  `make python` prints the choice.
SUPPORTED := python3.13 python3.12 python3.11
ifeq ($(origin PYTHON),undefined)
PYTHON := $(shell for p in $(SUPPORTED); do \
	  if $$p -c 'import sys; sys.exit(not (3, 11) <= sys.version_info[:2] <= (3, 13))' >/dev/null 2>&1; then \
	    echo $$p; break; fi; done)
endif
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: book test clean python

python:
	@test -n "$(PYTHON)" || { echo "no supported Python found: install python3.13, python3.12 or python3.11 (or set PYTHON=/path/to/python3.x)"; exit 1; }
	@$(PYTHON) -c 'import sys; print(sys.executable, "%d.%d.%d" % sys.version_info[:3])' 2>/dev/null || { echo "$(PYTHON) does not run: install python3.13, python3.12 or python3.11 (or set PYTHON=/path/to/python3.x)"; exit 1; }

$(BIN)/python:
	@$(MAKE) --no-print-directory -s python PYTHON="$(PYTHON)"
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): $(BIN)/python environment.txt pyproject.toml
	$(BIN)/python -m pip install --quiet -r environment.txt
	touch $(STAMP)

book: $(STAMP)
	OPENBLAS_NUM_THREADS=1 $(BIN)/jupyter-book build . -W -n --keep-going
	$(BIN)/python tools/check_book.py _build/html
	@echo "Book built: _build/html/index.html"

# One BLAS thread per process: the numerics are many small matrices, and two pytest workers on two
# cores with a multi-threaded BLAS each are several times slower than with one thread each.
test: $(STAMP)
	OPENBLAS_NUM_THREADS=1 MPLBACKEND=Agg $(BIN)/python -m pytest tests/ -n 2
	OPENBLAS_NUM_THREADS=1 $(BIN)/python -m pytest --nbval-lax notebooks/ -n 2 --dist loadfile

clean:
	rm -rf _build .pytest_cache
