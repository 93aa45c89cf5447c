"""The faults the library and the CLI are tested against, and what happens when each occurs.

:data:`FAULTS` is the one list: every record names the test of ``tests/test_faults.py`` that
makes the fault really happen (truncated files, SIGINT/SIGTERM sent to a child process,
directories made unwritable for a child without the file-permission capabilities, ...), and
that test module checks that its tests and this list agree.  The README's reliability table
is generated from it (``python -m ghame_lib.reliability --readme README.md``) and checked by
the same tests, so the table cannot claim a behaviour no test checks.

Examples
--------
>>> print(markdown_table(FAULTS[:1]).splitlines()[0])
| # | fault injected | what happens | nothing lost |
"""

from __future__ import annotations

import argparse
import re
from dataclasses import dataclass
from pathlib import Path

__all__ = ["Fault", "FAULTS", "markdown_table", "update_readme", "BEGIN", "END"]

BEGIN = "<!-- reliability:begin -->"
END = "<!-- reliability:end -->"


@dataclass(frozen=True)
class Fault:
    """One injected fault: the issue item, the fault, the behaviour, what is kept, the test."""

    item: int
    fault: str
    behaviour: str
    kept: str
    test: str


FAULTS = (
    Fault(1, "`simulate --rrd FILE`: the recording fails half-way (exception inside the writer)",
          "the error propagates; the temporary file is removed", "previous FILE byte for byte, no partial file",
          "test_rrd_write_interrupted_keeps_the_previous_file"),
    Fault(1, "SIGTERM to `simulate --rrd FILE` while the recording is being written",
          "exit 143, one line `terminated`", "previous FILE, no partial file",
          "test_sigterm_during_rrd_write_keeps_the_previous_file"),
    Fault(2, "`tune --out /nonexistent/dir/c.json`, `--rrd` onto a directory, `report --readme` on a "
             "file without markers",
          "exit 2 with a message naming the option and path, before any tuning, simulation or report",
          "no work wasted", "test_output_paths_are_checked_before_the_work"),
    Fault(2, "`--rrd` and `tune --out` into a read-only directory (child without CAP_DAC_OVERRIDE)",
          "exit 2: `directory ... is not writable`, before the work", "no work wasted",
          "test_read_only_output_directory_is_refused_first"),
    Fault(3, "`GHAME_CACHE_DIR` names a file; the cache directory vanishes during the computation",
          "result returned, one warning `not cached` on stderr", "the result",
          "test_unusable_cache_still_returns_the_result"),
    Fault(3, "read-only cache directory (child without CAP_DAC_OVERRIDE), with and without the entry",
          "a valid entry is read; a new result is returned with a warning, exit 0", "the result, the entries",
          "test_read_only_cache_is_read_and_never_fatal"),
    Fault(4, "cache entry truncated, overwritten with garbage, a foreign pickle, or an authentic entry "
             "whose load raises ValueError / OverflowError / UnicodeDecodeError",
          "a miss: one warning, recomputed, entry replaced atomically; the next run hits",
          "later runs work without deleting `.cache/`", "test_corrupt_cache_entries_are_recomputed"),
    Fault(5, "symlinks planted at the entry, lock and key paths; a planted code-running pickle",
          "no link followed, the planted pickle never unpickled; directory 0700, key 0600",
          "the link targets untouched", "test_cache_is_safe_on_a_shared_directory"),
    Fault(6, "`--json` of every command, a destabilising controller (Kq > 0) and an unstable loop",
          "strict JSON (no NaN/Infinity): non-finite numbers are `null`, documented per key in `--help`",
          "-", "test_every_command_prints_strict_json"),
    Fault(7, "SIGINT (Ctrl-C to the process group) during `tune --workers 2 --out FILE`",
          "one line `interrupted`, exit 130, no traceback, no worker process left", "previous FILE",
          "test_ctrl_c_exits_130_without_orphans"),
    Fault(8, "`--starts 10**9`, `--samples 10**9`, `--workers 10**6`, `--rrd-every 0`, `--seed -1` "
             "in every command",
          "exit 2 from the argument parser, naming the option and its range, before any work", "-",
          "test_count_options_are_bounded"),
    Fault(9, "`margins --models 1 1`, a binary controller file, `--percent inf`, Kq = 1e6, Ki = 1e308, "
             "an all-zero controller, `tol=0`, an untrimmable point",
          "exit 2 with a message naming the value (or `the loop cannot be formed`); no traceback",
          "-", "test_bad_input_never_prints_a_traceback"),
    Fault(10, "`linearize(percent=inf / 0 / 100)`, `uncertain=\"cm1\"`, controller values `true` and "
              "`\"-34.4\"`",
          "ValueError / TypeError naming the argument", "-", "test_library_refuses_silent_wrong_results"),
    Fault(11, "an unknown controller name", "the message lists thesis-nominal, thesis-grid, ours-nominal, "
              "ours-grid or a JSON file", "-", "test_unknown_controller_lists_every_name"),
    Fault(12, "a controller that drives the elevons into their rate limit and never settles",
          "the case counts as failed, with counts per kind (diverged, non-finite, rate limit, not settled)",
          "-", "test_sweep_failures_include_rate_limit_and_unsettled"),
    Fault(13, "no supported Python on the PATH, a broken `python3.13` shim, `PYTHON=...`",
          "`make` picks the newest working python3.13/3.12/3.11 or PYTHON, else says what to install",
          "-", "test_makefile_finds_a_supported_interpreter"),
)
"""Every fault of issue 11 with the test that injects it."""


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def markdown_table(faults=FAULTS) -> str:
    """The reliability table (markdown), one row per fault."""
    lines = ["| # | fault injected | what happens | nothing lost |", "| ---: | --- | --- | --- |"]
    for f in faults:
        lines.append(f"| {f.item} | {_cell(f.fault)} | {_cell(f.behaviour)} | {_cell(f.kept)} |")
    return "\n".join(lines)


def _pattern():
    return re.compile(re.escape(BEGIN) + r"(.*?)" + re.escape(END), re.S)


def readme_block(text: str) -> str:
    """The table between :data:`BEGIN` and :data:`END` in ``text`` (``ValueError`` unless exactly one)."""
    found = _pattern().findall(text)
    if len(found) != 1:
        raise ValueError(f"expected exactly one {BEGIN} ... {END} block")
    return found[0].strip()


def update_readme(path) -> bool:
    """Rewrite the reliability table of a README in place (atomically); returns whether it changed."""
    from ghame_lib.outputs import atomic_write_text

    path = Path(path)
    old = path.read_text()
    readme_block(old)
    new = _pattern().sub(lambda _m: f"{BEGIN}\n{markdown_table()}\n{END}", old)
    if new != old:
        atomic_write_text(path, new)
    return new != old


def main(argv=None) -> int:
    """``python -m ghame_lib.reliability [--readme FILE]``: print the table or rewrite it in FILE."""
    ap = argparse.ArgumentParser(prog="python -m ghame_lib.reliability", description=__doc__.splitlines()[0])
    ap.add_argument("--readme", default=None, metavar="FILE", help="rewrite the table in FILE")
    args = ap.parse_args(argv)
    if args.readme:
        try:
            changed = update_readme(args.readme)
        except (OSError, ValueError) as exc:
            print(f"error: {exc}")
            return 2
        print(f"{args.readme}: {'updated' if changed else 'unchanged'}")
    else:
        print(markdown_table())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
