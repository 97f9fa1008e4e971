"""`make aot` (python -m gimbal_ws.engine.aot) says whether it built the compiled loop and the nodes'
compiled kernels or reused the ones built before for these kernels, and where they are."""

from __future__ import annotations

import subprocess

from gimbal_common import compiled
from gimbal_ws.engine import aot


def test_a_module_built_before_is_reused_and_said(tmp_path, monkeypatch, capsys):
    path = tmp_path / "aot" / "0123456789abcdef" / "gimbal_steploop_aot.so"
    path.parent.mkdir(parents=True)
    path.write_bytes(b"built before")
    monkeypatch.setattr(aot, "module_path", lambda: path)
    monkeypatch.setattr(aot, "node_builds", lambda: ())
    assert aot.main([]) == 0
    assert capsys.readouterr().err == (
        f"gimbal_ws.engine.aot: reused the compiled loop {path} (built for these kernels)\n"
    )
    assert aot.ensure_built(quiet=True) == path and capsys.readouterr().err == ""


def test_a_build_is_said_with_where_it_went(tmp_path, monkeypatch, capsys):
    path = tmp_path / "aot" / "0123456789abcdef" / "gimbal_steploop_aot.so"
    monkeypatch.setattr(aot, "module_path", lambda: path)
    monkeypatch.setattr(aot, "node_builds", lambda: ())
    builds = []

    def build(argv, **kwargs):  # the child that compiles: writes the module where it is told
        into = argv[argv.index("--build-into") + 1]
        builds.append(into)
        with open(into, "wb") as f:
            f.write(b"compiled")
        return subprocess.CompletedProcess(argv, 0, "", "")

    monkeypatch.setattr(aot.subprocess, "run", build)
    assert aot.main([]) == 0
    err = capsys.readouterr().err
    assert err.startswith(f"gimbal_ws.engine.aot: built the compiled loop {path} (") and err.endswith(" s)\n")
    assert path.read_bytes() == b"compiled" and len(builds) == 1


def test_the_nodes_kernels_are_built_after_the_loop_each_said(tmp_path, monkeypatch, capsys):
    loop = tmp_path / "aot" / "0123456789abcdef" / "gimbal_steploop_aot.so"
    loop.parent.mkdir(parents=True)
    loop.write_bytes(b"built before")
    monkeypatch.setattr(aot, "module_path", lambda: loop)
    paths = {b.name: tmp_path / "aot" / f"{i:016x}" / f"{b.name}.so" for i, b in enumerate(aot.node_builds())}
    monkeypatch.setattr(compiled, "module_path", lambda b: paths[b.name])
    built = []

    def build(argv, **kwargs):
        into = argv[argv.index("--build-into") + 1]
        built.append(argv[argv.index("--kernels") + 1])
        with open(into, "wb") as f:
            f.write(b"compiled")
        return subprocess.CompletedProcess(argv, 0, "", "")

    monkeypatch.setattr(aot.subprocess, "run", build)
    assert aot.main([]) == 0
    lines = capsys.readouterr().err.splitlines()
    assert built == list(paths) and len(lines) == 1 + len(paths)
    assert lines[0] == f"gimbal_ws.engine.aot: reused the compiled loop {loop} (built for these kernels)"
    for line, (name, path) in zip(lines[1:], paths.items(), strict=True):
        assert line.startswith(f"gimbal_ws.engine.aot: built the compiled kernels {name} {path} (")
        assert path.read_bytes() == b"compiled"
