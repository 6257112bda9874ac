"""A bake's progress on stderr: a live display on a terminal, plain lines a CI log can read.

BakeProgress listens to burnbake.run.bake.bake(): its phases (load; compile, the first run's
kernel compilation, or prepare, when numba's cache already holds them; bake, the frames;
finish, the file committed) and its frames. Rates and the ETA count from the first frame on,
so neither loading nor compiling distorts them; with the bake's timing() the rate is the
simulation's alone (the summary's figure), and the ETA follows the last frames' pace and counts
the frames still queued for the writer.

On a terminal it draws with rich (a spinner and the time so far while a phase runs, which is
what tells a user a 40-second compile has not hung; then a bar with frames, steps/s and ETA);
elsewhere it prints a line when a phase starts and ends, and a frame line at most every
``every`` seconds, plus the last frame.
"""

from __future__ import annotations

import sys
import time

# what each phase is called while it runs, and when it is done (with its seconds)
_RUNNING = {
    "load": "loading {mesh}",
    "compile": "compiling kernels (first run; numba caches them for later bakes)",
    "prepare": "loading the kernels and building the model",
    "finish": "writing the last frames and committing {output}",
}
_DONE = {
    "load": "loaded the preset and the mesh in {s:.1f} s",
    "compile": "compiled the kernels in {s:.1f} s",
    "prepare": "kernels loaded and model built in {s:.1f} s",
    "finish": "committed in {s:.1f} s",
}


class BakeProgress:
    """stream: where to draw (stderr); live: rich's live display (default: when the stream is
    a terminal); every: seconds between plain frame lines; clock: seconds (tests patch it)."""

    def __init__(self, stream=None, *, live: bool | None = None, every: float = 2.0,
                 clock=time.perf_counter):
        self.stream = stream if stream is not None else sys.stderr
        if live is None:
            isatty = getattr(self.stream, "isatty", None)
            live = bool(isatty and isatty())
        self.every = every
        self.clock = clock
        self.current: tuple[str, float] | None = None  # (phase, start) while one runs
        self.first: tuple[float, int] | None = None  # (clock, steps) at the first frame
        self.last_line = -1e9
        self.total = 0
        self.simulated: float | None = None  # the simulation's own seconds (timing())
        self.unwritten = 0  # frames handed to the writer and not yet written
        self.recent: list[float] = []  # clock at the last frames: the ETA's pace
        self._rich = _RichView(self.stream) if live else None

    def __enter__(self) -> BakeProgress:
        if self._rich is not None:
            self._rich.start()
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:  # a failed bake's last phase did not finish: say nothing of it
            self._end_phase()
        if self._rich is not None:
            self._rich.stop()

    def _say(self, text: str) -> None:
        """One plain line (no live display)."""
        print(f"burnbake: {text}", file=self.stream, flush=True)

    def _end_phase(self) -> None:
        if self.current is None:
            return
        name, t0 = self.current
        self.current = None
        if name == "bake":
            return
        done = _DONE[name].format(s=self.clock() - t0)
        if self._rich is not None:
            self._rich.end_phase(done)
        else:
            self._say(done)

    def phase(self, name: str, **info) -> None:
        self._end_phase()
        self.current = (name, self.clock())
        if name == "bake":
            self.total = int(info.get("total", 0))
            if self._rich is not None:
                self._rich.start_frames(self.total)
            else:
                self._say(f"baking {self.total} frames, {info.get('steps_per_frame', '?')} "
                          "steps each")
            return
        if name == "compile" and info.get("cached") is None:
            text = "compiling the kernels, or loading them from numba's cache"
        else:
            text = _RUNNING[name].format(**{"mesh": "", "output": "", **info})
        if self._rich is not None:
            self._rich.start_phase(text)
        elif name != "load":  # the inputs are still being checked: a bad one is the only line
            self._say(text)

    def timing(self, simulate_seconds: float, unwritten: int) -> None:
        """What the bake says before each frame: the simulation's seconds so far (the rate the
        bar shows is the one the summary reports: steps over these), and the frames queued
        for the writer (still to write: the ETA counts them)."""
        self.simulated = simulate_seconds
        self.unwritten = unwritten

    # the ETA's pace: the last frames' (later frames burn more, and cost more than early ones)
    PACE_FRAMES = 8

    def __call__(self, done: int, total: int, steps: int, seconds: float) -> None:
        now = self.clock()
        if self.first is None:
            self.first = (now, steps)
        self.recent = (self.recent + [now])[-(self.PACE_FRAMES + 1):]
        t0, s0 = self.first
        span = now - t0
        if done > 1 and span > 0:
            if self.simulated:
                steps_rate = steps / self.simulated
            else:
                steps_rate = (steps - s0) / span
            pace = (self.recent[-1] - self.recent[0]) / (len(self.recent) - 1)
            rate = f"{steps_rate:,.0f} steps/s"
            eta = f"ETA {(total - done + self.unwritten) * pace:.1f}s"
        else:
            rate, eta = "- steps/s", "ETA -"
        if self._rich is not None:
            self._rich.frame(done, steps, rate, eta)
            if done == total:
                self._end_phase()
            return
        if done != total and now - self.last_line < self.every:
            return
        self.last_line = now
        self._say(f"frame {done}/{total}  steps {steps}  {rate}  elapsed {seconds:.1f}s  {eta}")


class _RichView:
    """The live display: the running phase (a spinner and its time so far) or the frames' bar
    in a live area that is cleared when the bake ends; each finished phase printed above it as
    a line that stays. A bake that fails therefore leaves only the phases it finished."""

    def __init__(self, stream):
        from rich.console import Console
        from rich.progress import (BarColumn, Progress, SpinnerColumn, TextColumn,
                                   TimeElapsedColumn)
        from rich.text import Text

        class FramesBar(BarColumn):  # a bar for the frames only; a phase has its spinner
            def render(self, task):
                return super().render(task) if task.fields["frames"] else Text("")

        self.progress = Progress(
            SpinnerColumn(), TextColumn("{task.description}"), FramesBar(bar_width=30),
            TextColumn("{task.fields[frames]}"), TextColumn("{task.fields[rate]}"),
            TextColumn("{task.fields[eta]}"), TimeElapsedColumn(),
            console=Console(file=stream, stderr=stream is sys.stderr), transient=True,
        )
        self.task = None
        self.total = 0

    def start(self) -> None:
        self.progress.start()

    def stop(self) -> None:
        self.progress.stop()

    def _done(self, text: str) -> None:
        if self.task is not None:
            self.progress.remove_task(self.task)
            self.task = None
        self.progress.console.print(f"[green]✓[/green] {text}", highlight=False)

    def start_phase(self, text: str) -> None:
        # no total: an indeterminate task (a spinner) with its time so far
        self.task = self.progress.add_task(text, total=None, frames="", rate="", eta="")

    def end_phase(self, text: str) -> None:
        self._done(text)

    def start_frames(self, total: int) -> None:
        self.total = total
        self.task = self.progress.add_task("baking", total=total, frames=f"0/{total} frames",
                                           rate="", eta="")

    def frame(self, done: int, steps: int, rate: str, eta: str) -> None:
        self.progress.update(self.task, completed=done, rate=rate, eta=eta,
                             frames=f"{done}/{self.total} frames")
        if done == self.total:
            task = next(t for t in self.progress.tasks if t.id == self.task)
            self._done(f"baked {done} frames ({steps} steps) in {task.elapsed or 0.0:.1f} s")
