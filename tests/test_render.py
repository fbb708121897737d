"""Tests for qcar_env.render (headless matplotlib/Agg drawing, pygame human mode)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from qcar_env.render import Frame, Renderer, render_rgb

W, H = 240, 200  # small images keep the tests fast


@pytest.fixture
def frame() -> Frame:
    return Frame(t=1.25, z_s=0.012, z_u=-0.004, road=0.003, voltage=1.2, v_max=2.5,
                 force=-345.6, damper="bouc_wen")


def test_shape_dtype(frame: Frame) -> None:
    img = render_rgb(frame, width=W, height=H)
    assert isinstance(img, np.ndarray)
    assert img.shape == (H, W, 3)
    assert img.dtype == np.uint8
    default = render_rgb(frame)
    assert default.shape == (480, 480, 3)


@pytest.mark.parametrize("size", [(333, 211), (211, 333)])
def test_odd_sizes(frame: Frame, size: tuple[int, int]) -> None:
    w, h = size
    assert render_rgb(frame, width=w, height=h).shape == (h, w, 3)


def test_not_blank(frame: Frame) -> None:
    img = render_rgb(frame, width=W, height=H)
    colours = np.unique(img.reshape(-1, 3), axis=0)
    assert len(colours) >= 8
    assert img.std() > 10.0


def test_deterministic(frame: Frame) -> None:
    a = render_rgb(frame, width=W, height=H)
    b = render_rgb(dataclasses.replace(frame), width=W, height=H)
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("field", ["z_s", "z_u", "road"])
def test_motion_changes_pixels(frame: Frame, field: str) -> None:
    a = render_rgb(frame, width=W, height=H)
    moved = dataclasses.replace(frame, **{field: getattr(frame, field) + 0.02})
    b = render_rgb(moved, width=W, height=H)
    assert (a != b).any(axis=-1).sum() > 50


def test_voltage_changes_pixels(frame: Frame) -> None:
    a = render_rgb(frame, width=W, height=H)
    b = render_rgb(dataclasses.replace(frame, voltage=frame.v_max), width=W, height=H)
    assert not np.array_equal(a, b)


def test_non_finite_values_do_not_crash(frame: Frame) -> None:
    bad = dataclasses.replace(frame, z_s=float("nan"), force=float("inf"), v_max=0.0)
    assert render_rgb(bad, width=W, height=H).shape == (H, W, 3)


def test_renderer_reuse_matches_fresh(frame: Frame) -> None:
    r = Renderer("rgb_array", fps=50, width=W, height=H)
    try:
        rng = np.random.default_rng(0)
        for i in range(20):
            f = dataclasses.replace(frame, t=0.02 * i, z_s=float(rng.normal(0, 0.02)),
                                    z_u=float(rng.normal(0, 0.01)), road=float(rng.normal(0, 0.01)),
                                    voltage=float(rng.uniform(0, 2.5)), force=float(rng.normal(0, 500)),
                                    damper="passive" if i % 2 else "bouc_wen")
            img = r.render(f)
            assert img is not None and img.shape == (H, W, 3) and img.dtype == np.uint8
        last = r.render(frame)
    finally:
        r.close()
    np.testing.assert_array_equal(last, render_rgb(frame, width=W, height=H))


def test_renderer_returns_independent_arrays(frame: Frame) -> None:
    r = Renderer("rgb_array", fps=50, width=W, height=H)
    a = r.render(frame)
    a_copy = a.copy()
    r.render(dataclasses.replace(frame, z_s=-0.03))
    r.close()
    np.testing.assert_array_equal(a, a_copy)


def test_close_twice(frame: Frame) -> None:
    r = Renderer("rgb_array", fps=50, width=W, height=H)
    r.close()  # before any frame
    r.render(frame)
    r.close()
    r.close()


def test_human_mode_dummy_display(frame: Frame, monkeypatch: pytest.MonkeyPatch) -> None:
    import pygame  # noqa: F401  (a dependency: render_mode="human")
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    monkeypatch.setenv("SDL_AUDIODRIVER", "dummy")
    r = Renderer("human", fps=200, width=W, height=H)
    try:
        for i in range(3):
            assert r.render(dataclasses.replace(frame, t=0.005 * i)) is None
    finally:
        r.close()
    r.close()


def test_human_mode_without_display_raises(frame: Frame, monkeypatch: pytest.MonkeyPatch) -> None:
    import pygame
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")

    def no_display(*args, **kwargs):
        raise pygame.error("No available video device")

    monkeypatch.setattr(pygame.display, "set_mode", no_display)
    r = Renderer("human", fps=30, width=W, height=H)
    with pytest.raises(RuntimeError, match="rgb_array"):
        r.render(frame)
    r.close()
    r.close()


def test_unknown_render_mode() -> None:
    with pytest.raises(ValueError) as exc:
        Renderer("ansi", fps=30)
    msg = str(exc.value)
    assert "human" in msg and "rgb_array" in msg


def test_import_is_lazy() -> None:
    """Loading the module file itself (not the package __init__) imports neither
    matplotlib nor pygame."""
    import subprocess
    import sys

    import qcar_env.render as mod

    code = (
        "import importlib.util, sys\n"
        f"spec = importlib.util.spec_from_file_location('_qcar_render', {mod.__file__!r})\n"
        "m = importlib.util.module_from_spec(spec); sys.modules['_qcar_render'] = m\n"
        "spec.loader.exec_module(m)\n"
        "assert 'matplotlib' not in sys.modules, 'matplotlib imported'\n"
        "assert 'pygame' not in sys.modules, 'pygame imported'\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
