"""The rendering tests' gate (tests/_gl.py): skip without GL, fail when CI requires GL."""

from __future__ import annotations

import _gl
import pytest


def test_missing_gl_skips_unless_required(monkeypatch):
    monkeypatch.setattr(_gl, "gl_backend_error", lambda: "no OpenGL backend (test)")
    monkeypatch.delenv(_gl.REQUIRE_GL_VAR, raising=False)
    with pytest.raises(pytest.skip.Exception, match="no OpenGL backend"):
        _gl.require_gl()
    monkeypatch.setenv(_gl.REQUIRE_GL_VAR, "1")
    with pytest.raises(pytest.fail.Exception, match="TACTILEPOSE_REQUIRE_GL=1 but no OpenGL"):
        _gl.require_gl()


def test_present_gl_passes_either_way(monkeypatch):
    monkeypatch.setattr(_gl, "gl_backend_error", lambda: None)
    monkeypatch.setenv(_gl.REQUIRE_GL_VAR, "1")
    _gl.require_gl()
