"""The one progress bar of the ``factory`` command (runs and campaigns), on stderr.

``--progress auto`` shows it only on a terminal (not with ``TERM=dumb``) and only once
the work has taken 2 s of wall time; ``always`` shows it at once, also into a pipe;
``never`` not at all. The bar itself is tqdm's (throttled redraws, one line, a newline
when it closes); the text beside it is ours:

* a run: ``[####------] 40.0%  16h/1d16h simulated  5.2 sim-h/s  11.1 s elapsed  ETA 16.7 s``
  (:meth:`ProgressBar.for_run`);
* a campaign: ``[####------] 4/10 replications  12/min  20 s elapsed  ETA 30 s``
  (:meth:`ProgressBar.for_campaign`; the rate counts only the replications run now,
  not the ones a resumed campaign found done).

>>> import io
>>> out = io.StringIO()
>>> bar = ProgressBar.for_campaign("always", out)
>>> bar.update(2, 4); bar.update(4, 4); bar.close()
>>> "4/4 replications" in out.getvalue(), out.getvalue().endswith("\\n")
(True, True)
>>> quiet = ProgressBar.for_run("never", io.StringIO())
>>> quiet.enabled
False
"""

from __future__ import annotations

import math
import os
import sys
import time
from collections.abc import Callable
from typing import Any, TextIO

from ..sim.timeparse import format_duration

__all__ = ["PROGRESS_MODES", "ProgressBar", "add_progress_argument"]

#: The values of ``--progress``.
PROGRESS_MODES = ("auto", "always", "never")
#: Wall seconds before ``auto`` shows the bar.
AUTO_DELAY_S = 2.0
_WIDTH = 30  # characters of the bar
_REDRAW_S = 0.25  # least wall seconds between two redraws

Describe = Callable[[float, float, float, float], str]


def add_progress_argument(parser: Any, help_text: str) -> None:
    """Add ``--progress auto|always|never`` to a command's parser."""
    parser.add_argument("--progress", choices=PROGRESS_MODES, default="auto", help=help_text)


class ProgressBar:
    """A progress bar on ``stream`` (see the module docstring).

    Args:
        mode: ``auto``, ``always`` or ``never``.
        stream: where it is drawn (stderr).
        describe: ``describe(done, total, first, elapsed_s)``, the text beside the bar.
        percent: show the percentage after the bar.
    """

    def __init__(self, mode: str, stream: TextIO, describe: Describe, *, percent: bool) -> None:
        if mode not in PROGRESS_MODES:
            raise ValueError(f"progress must be one of {', '.join(PROGRESS_MODES)}, got {mode!r}")
        self.stream = stream
        isatty = stream.isatty()
        self.enabled = mode == "always" or (mode == "auto" and bool(isatty) and os.environ.get("TERM") != "dumb")
        self.delay = 0.0 if mode == "always" else AUTO_DELAY_S
        self.describe = describe
        self.percent = percent
        self.t0 = time.perf_counter()
        #: The last ``done`` reported, and the first (a resumed campaign's finished replications).
        self.done = 0.0
        self.first: float | None = None
        self._bar: Any = None

    @classmethod
    def for_run(cls, mode: str, stream: TextIO | None = None) -> ProgressBar:
        """The bar of ``factory run``: ``update(now_s, until_s)`` in simulated seconds."""
        return cls(mode, stream if stream is not None else sys.stderr, _run_text, percent=True)

    @classmethod
    def for_campaign(cls, mode: str, stream: TextIO | None = None) -> ProgressBar:
        """The bar of ``factory campaign``: ``update(done, total)`` in replications."""
        return cls(mode, stream if stream is not None else sys.stderr, _campaign_text, percent=False)

    def update(self, done: float, total: float) -> None:
        """``done`` of ``total`` is finished now."""
        self.done = done
        if self.first is None:
            self.first = done
        if not self.enabled:
            return
        text = self.describe(done, total, self.first, time.perf_counter() - self.t0)
        bar = self._bar
        if bar is None:
            bar = self._bar = self._open(total, text)
        if bar.total != total:
            bar.total = total
        bar.set_description_str(text, refresh=False)
        step = done - bar.n
        if step > 0:
            bar.update(step)  # tqdm redraws at most every 0.25 s, and not before the delay

    def _open(self, total: float, text: str) -> Any:
        from tqdm import tqdm  # only when a bar is drawn: `factory --help` does not pay for it

        percent = " {percentage:5.1f}%" if self.percent else ""
        return tqdm(
            total=total,
            initial=self.done,
            desc=text,
            file=self.stream,
            delay=self.delay,
            mininterval=_REDRAW_S,
            miniters=0,
            ascii="-#",
            bar_format=f"[{{bar:{_WIDTH}}}]{percent}  {{desc}}",
            dynamic_ncols=False,
            ncols=None,
            leave=True,
        )

    def close(self) -> None:
        """Draw the last state and end the line, if the bar was drawn at all."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None


def _run_text(now: float, until: float, first: float, elapsed: float) -> str:
    rate = now / elapsed if elapsed > 0 else math.inf
    eta = (until - now) / rate if rate > 0 and math.isfinite(rate) else 0.0
    return (
        f"{format_duration(now)}/{format_duration(until)} simulated  "
        f"{rate / 3600:.3g} sim-h/s  {elapsed:.1f} s elapsed  ETA {eta:.1f} s"
    )


def _campaign_text(done: float, total: float, first: float, elapsed: float) -> str:
    ran = done - first
    rate = ran / elapsed * 60.0 if elapsed > 0 else 0.0
    eta = (total - done) / rate * 60.0 if rate > 0 else math.nan
    eta_s = "-" if math.isnan(eta) else f"{eta:.0f} s"
    return f"{int(done)}/{int(total)} replications  {rate:.3g}/min  {elapsed:.0f} s elapsed  ETA {eta_s}"
