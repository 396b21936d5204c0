"""Animation and live viewer: frames, sizes, the network side panel against the episode."""
import json
import os
import shutil
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest

from swarmlab.tools import animate
from swarmlab.core import assembly


@pytest.fixture(scope="module")
def snn(shared_data_module):
    """The authors' 7-node mill on a short episode."""
    episode = assembly.episode_for(["controller=snn", "optimizer=eons", "world.ticks=60", "fitness.window=30"])
    data = json.loads((shared_data_module / "networks" / "authors_mill_7node.json").read_text())
    genome = episode.controller.genome_from_json(data)
    return episode, genome, animate.record(episode, genome, 0)


@pytest.fixture(scope="module")
def shared_data_module():
    from conftest import DATA

    return DATA


@pytest.mark.parametrize("suffix", [".mp4", ".gif"])
def test_rendered_file_has_the_frames_and_size(snn, tmp_path, suffix):
    _, _, rec = snn
    out = tmp_path / f"a{suffix}"
    info = animate.render(rec, out, every=3, width=640)
    assert info["frames"] == 20 and (info["width"], info["height"]) == (640, 360)  # 60 ticks, every 3rd
    if suffix == ".mp4":
        import imageio_ffmpeg

        reader = imageio_ffmpeg.read_frames(str(out))
        meta = next(reader)
        frames = sum(1 for _ in reader)
        assert tuple(meta["size"]) == (640, 360) and frames == 20
    else:
        from PIL import Image

        with Image.open(out) as im:
            assert im.size == (640, 360) and im.n_frames == 20
    assert not list(tmp_path.glob(".*partial*"))


def test_frames_change_and_ticks_limit(snn):
    _, _, rec = snn
    scene = animate.Scene(rec, agent=2, width=640)
    a, b = scene.frame(0), scene.frame(40)
    assert a.shape == (360, 640, 3) and a.dtype == np.uint8 and (a != b).any()
    assert list(animate.frame_ticks(1000, every=4, ticks=20)) == [0, 4, 8, 12, 16]
    assert len(animate.frame_ticks(1000)) == 1000


def test_side_panel_is_the_agents_own_network(snn):
    """Decoding the traced output counts gives the turn rate the agent really turned with."""
    episode, _, rec = snn
    agent = 3
    view = animate.NetworkView(rec, agent)
    dt = episode.dynamics.cfg.dt
    _, heading0 = episode.world.spawn([0])
    heading = np.concatenate([[heading0[0, agent]], rec.trajectory[:, agent, 2]])
    turned = np.angle(np.exp(1j * np.diff(heading))) / dt
    assert np.allclose(view.controls[:, 1], turned, atol=1e-9)
    assert view.fired.shape == (rec.ticks, 7) and view.fired.any()


def test_output_labels(snn):
    """The decoder's labels of its outputs, as the panel draws them."""
    from swarmlab.components.decoders import RateConfig, RateDecoder

    assert RateDecoder(RateConfig()).output_labels() == ["out0: -v", "out1: +v", "out2: -w", "out3: +w"]
    assert RateDecoder(RateConfig(sign_w=-1.0)).output_labels()[2:] == ["out2: +w", "out3: -w"]
    assert snn[2].codec["output_labels"] == ["out0: -v", "out1: +v", "out2: -w", "out3: +w"]
    assert snn[2].codec["input_labels"] == ["in0 (h=0)", "in1 (h=1)"]


def test_layout_inputs_top_outputs_bottom(snn):
    _, genome, _ = snn
    pos = animate.layout(genome)
    assert all(pos[n][1] == 1.0 for n in genome.inputs) and all(pos[n][1] == 0.0 for n in genome.outputs)
    assert all(0 < pos[n][1] < 1 for n in genome.hidden_ids)


def test_viewer_controls(snn):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from swarmlab.tools.viewer import Viewer

    _, _, rec = snn
    fig = Figure(figsize=animate.FIG_SIZE, dpi=50)
    FigureCanvasAgg(fig)
    v = Viewer(rec, agent=0, figure=fig)
    key = lambda k: v.on_key(SimpleNamespace(key=k))
    v.advance()
    assert v.tick == 1 and v.playing
    key(" ")
    assert not v.playing
    v.advance()
    assert v.tick == 1
    key("right"), key("right"), key("left")
    assert v.tick == 2
    key("+"), key("+")
    assert v.speed == 4
    key(" "), v.advance()
    assert v.tick == 6
    key("up")
    assert v.agent == 1 and v.scene.view is not None
    key("down"), key("down")
    assert v.agent == rec.n_agents - 1
    x, y = rec.trajectory[v.tick, 4, :2]
    v.on_click(SimpleNamespace(inaxes=v.scene.ax, xdata=x, ydata=y))
    assert v.agent == 4
    for _ in range(100):
        v.advance()
    assert v.tick == rec.ticks - 1 and not v.playing  # stops at the end


def test_viewer_headless_renders_a_file(tmp_path, monkeypatch, capsys, shared_data_module):
    from swarmlab.tools import viewer

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(viewer.sys, "platform", "linux")
    out = tmp_path / "v.mp4"
    net = shared_data_module / "networks" / "authors_mill_7node.json"
    viewer.main([f"genome={net}", "world.ticks=30", "fitness.window=10", f"out={out}"])
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 1 and "no display" in lines[0] and str(out) in lines[0]
    assert out.stat().st_size > 0


def test_animate_bad_input_one_line(tmp_path, capsys, shared_data_module):
    net = shared_data_module / "networks" / "authors_mill_7node.json"
    for argv in ([], [f"genome={tmp_path / 'nope.json'}"], [f"genome={net}", "agent=99"],
                 [f"genome={net}", "every=0"], [f"genome={net}", f"out={tmp_path / 'a.avi'}"]):
        with pytest.raises(SystemExit) as e:
            animate.main(argv)
        err = capsys.readouterr().err.strip().splitlines()
        assert e.value.code == 2 and len(err) == 1 and err[0].startswith("swarmlab-animate: error: "), err


@pytest.mark.skipif(not (shutil.which("Xvfb") and shutil.which("xdotool")), reason="needs Xvfb and xdotool")
def test_viewer_in_a_real_window(tmp_path, shared_data_module):
    """The viewer on a real (virtual) X display: a Tk window opens, takes keys and closes on q."""
    read, write = os.pipe()
    xvfb = subprocess.Popen(["Xvfb", "-displayfd", str(write), "-screen", "0", "1400x900x24"], pass_fds=(write,),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(write)
    try:
        display = ":" + os.read(read, 16).decode().strip()
        env = {**os.environ, "DISPLAY": display, "MPLBACKEND": "TkAgg"}
        net = shared_data_module / "networks" / "authors_mill_7node.json"
        view = subprocess.Popen([sys.executable, "-m", "swarmlab.tools.viewer", f"genome={net}", "world.ticks=200",
                                 "fitness.window=50"], env=env, cwd=tmp_path,
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        try:
            found = subprocess.run(["xdotool", "search", "--sync", "--name", "Figure"], env=env, capture_output=True,
                                   text=True, timeout=300)  # a cold kernel cache compiles first
            window = found.stdout.split()[0]
            for key in ("space", "Right", "plus", "Up", "q"):
                subprocess.run(["xdotool", "key", "--window", window, key], env=env, check=True, timeout=30,
                               capture_output=True)
            out, _ = view.communicate(timeout=120)
        finally:
            view.kill()
        assert view.returncode == 0, out
        assert "no display" not in out and not list(tmp_path.iterdir())  # a window, not a file
    finally:
        xvfb.kill()
        os.close(read)
