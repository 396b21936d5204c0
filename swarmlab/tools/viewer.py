"""Watch an episode live, with the same drawing as `swarmlab.tools.animate`:

    swarmlab-viewer genome=PATH [spawn=S] [agent=A] [trail=100] [out=PATH] [overrides ...]

Keys: space pause / play; right / left step one tick (and pause); + / - double / halve the
speed (ticks per frame); up / down next / previous agent for the side panel (or click an
agent); home back to tick 1; q closes the window.

Without a display (no $DISPLAY or $WAYLAND_DISPLAY on Linux, or no interactive matplotlib
backend), it says so in one line and renders the episode to a file instead (`out`, default
as `swarmlab.tools.animate`).
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

from swarmlab.core.errors import ConfigError
from swarmlab.core.paths import genome_path as genome_path_of
from swarmlab.tools import cli, inputs

PROG = "swarmlab-viewer"
USAGE = f"usage: {PROG} genome=PATH [spawn=S] [agent=A] [trail=100] [out=PATH] [overrides ...]"
KEYS = (cli.Key("genome", required=True), cli.Key("spawn", cli.integer(0, maximum=cli.MAX_SEED)),
        cli.Key("agent", cli.integer(0, maximum=cli.MAX_COUNT), 0), cli.Key("trail", cli.integer(0, maximum=cli.MAX_COUNT), 100),
        cli.Key("out"))
SPEEDS = (1, 2, 4, 8, 16, 32)  # ticks per frame


def has_display() -> bool:
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


class Viewer:
    """Playback state and controls over a `Scene` on an interactive (or any) figure."""

    def __init__(self, rec, agent: int = 0, trail: int = 100, figure=None):
        from swarmlab.tools.animate import Scene

        self.scene = Scene(rec, agent=agent, trail=trail, figure=figure, paint=False)
        for artist in self.scene.animated:  # a window redraws everything: no blitting
            artist.set_animated(False)
        self.rec = rec
        self.tick = 0
        self.playing = True
        self.speed_index = 0
        self.scene.update(0)

    @property
    def speed(self) -> int:
        return SPEEDS[self.speed_index]

    @property
    def agent(self) -> int:
        return self.scene.agent

    def on_key(self, event) -> None:
        key = getattr(event, "key", None)
        if key == " ":
            self.playing = not self.playing
        elif key in ("right", "."):
            self.playing = False
            self.tick = min(self.tick + 1, self.rec.ticks - 1)
        elif key in ("left", ","):
            self.playing = False
            self.tick = max(self.tick - 1, 0)
        elif key in ("+", "="):
            self.speed_index = min(self.speed_index + 1, len(SPEEDS) - 1)
        elif key in ("-", "_"):
            self.speed_index = max(self.speed_index - 1, 0)
        elif key in ("up", "n"):
            self.scene.select(self.agent + 1)
        elif key in ("down", "p"):
            self.scene.select(self.agent - 1)
        elif key == "home":
            self.tick = 0
        else:
            return
        self.redraw()

    def on_click(self, event) -> None:
        """A click in the arena selects the nearest agent."""
        import numpy as np

        if getattr(event, "inaxes", None) is not self.scene.ax or event.xdata is None:
            return
        xy = self.rec.trajectory[self.tick, :, :2]
        self.scene.select(int(np.argmin(np.hypot(xy[:, 0] - event.xdata, xy[:, 1] - event.ydata))))
        self.redraw()

    def advance(self, *_):
        """One frame of playback: `speed` ticks on, pausing at the last tick."""
        if self.playing:
            self.tick += self.speed
            if self.tick >= self.rec.ticks - 1:
                self.tick, self.playing = self.rec.ticks - 1, False
        self.scene.update(self.tick)
        return []

    def redraw(self) -> None:
        self.scene.update(self.tick)
        self.scene.fig.canvas.draw_idle()


def main(argv: list[str] | None = None) -> None:
    from swarmlab.tools import animate

    argv = sys.argv[1:] if argv is None else argv
    with cli.errors(PROG, also=(RuntimeError,)):  # imageio-ffmpeg's refusals are RuntimeErrors
        args = cli.parse(argv, KEYS, USAGE, __doc__)
        own, overrides = args.own, args.overrides
        genome_path = genome_path_of(own["genome"])  # a file, or a shipped network's name (as evaluate)
        trail = own["trail"]
        episode, genome, spawns = animate.load(genome_path, overrides)
        spawn = spawns.seeds("train")[0] if own["spawn"] is None else own["spawn"]
        agent = animate.check_agent(episode, own["agent"])
        figure = _window() if has_display() else None
        if figure is None:  # the file is checked before the episode runs
            out = Path(own["out"]) if own["out"] else animate.default_out(genome_path, spawn, agent)
            if out.suffix.lower() not in (".mp4", ".gif"):
                raise ConfigError(f"out={out}: expected a .mp4 or .gif file name")
            inputs.check_out_file("out", out)
        rec = animate.record(episode, genome, spawn)
        if figure is None:
            print(f"{PROG}: no display; rendering to {out} instead")
            animate.render(rec, out, agent=agent, trail=trail)
            return
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation

    viewer = Viewer(rec, agent=agent, trail=trail, figure=figure)
    figure.canvas.mpl_connect("key_press_event", viewer.on_key)
    figure.canvas.mpl_connect("button_press_event", viewer.on_click)
    figure.suptitle("space: pause  left/right: step  +/-: speed  up/down or click: agent", fontsize=8, y=0.995)
    _anim = FuncAnimation(figure, viewer.advance, interval=33, cache_frame_data=False)  # held: runs while shown
    plt.show()


def _window():
    """An interactive figure, or None when no interactive backend works here."""
    import matplotlib

    try:
        import matplotlib.pyplot as plt

        if matplotlib.get_backend().lower() in ("agg", "pdf", "svg", "ps", "cairo", "template"):
            plt.switch_backend("TkAgg")
        from swarmlab.tools.animate import FIG_SIZE

        return plt.figure(figsize=FIG_SIZE)
    except Exception:
        return None


if __name__ == "__main__":
    main()
