"""conbots tasks show: panels titled with the episode's name, a time colour bar, axis labels, and a
readable default for FC (a few episodes overlaid)."""

from __future__ import annotations

from conbots_cli.cli import tasks as tasks_cli
from conbots_cli.cli.app import main
from conbots_cli.tasks import get_task


def test_episode_names_come_from_the_task():
    assert get_task("wesl").episode_names("evaluate", 3) == ["a", "b", "c"]
    assert get_task("fc").episode_names("evaluate", 2) == ["#1", "#2"]  # FC names none


def _capture(monkeypatch):
    calls = []
    original = tasks_cli.draw_episodes

    def spy(task, episodes, out, title, names=None, overlay=False):
        calls.append({"count": len(episodes), "names": names, "overlay": overlay, "title": title})
        original(task, episodes, out, title, names, overlay)

    monkeypatch.setattr(tasks_cli, "draw_episodes", spy)
    return calls


def test_fc_default_is_a_few_overlaid_episodes(monkeypatch, tmp_path):
    calls = _capture(monkeypatch)
    assert main(["tasks", "show", "fc", "--out", str(tmp_path / "fc.png")]) == 0
    assert calls[-1]["overlay"] and calls[-1]["count"] == tasks_cli.OVERLAY_COUNT and "overlaid" in calls[-1]["title"]
    assert main(["tasks", "show", "fc", "--count", "6", "--out", str(tmp_path / "fc6.png")]) == 0
    assert not calls[-1]["overlay"] and calls[-1]["count"] == 6
    assert (tmp_path / "fc.png").stat().st_size > 10_000


def test_wesl_grid_titles_name_the_letters(monkeypatch, tmp_path):
    calls = _capture(monkeypatch)
    titles = []
    from matplotlib.axes import Axes

    original = Axes.set_title
    monkeypatch.setattr(Axes, "set_title", lambda self, text, *a, **k: (titles.append(text), original(self, text, *a, **k))[1])
    labels = []
    original_label = Axes.set_xlabel
    monkeypatch.setattr(Axes, "set_xlabel", lambda self, text, *a, **k: (labels.append(text), original_label(self, text, *a, **k))[1])
    original_y = Axes.set_ylabel
    monkeypatch.setattr(Axes, "set_ylabel", lambda self, text, *a, **k: (labels.append(text), original_y(self, text, *a, **k))[1])
    assert main(["tasks", "show", "wesl", "--count", "3", "--out", str(tmp_path / "w.png")]) == 0
    assert calls[-1]["names"] == ["a", "b", "c"] and not calls[-1]["overlay"]
    assert titles[:3] == ["wesl a (T=72 steps)", "wesl b (T=72 steps)", "wesl c (T=72 steps)"]
    assert "x (board units)" in labels and "time along the episode" in labels  # the colour bar's label
