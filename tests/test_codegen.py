"""The compiled-function cache (planners.codegen): same values as CasADi's interpreter, one
compilation per function, stale and corrupt entries rebuilt, concurrent installs safe, and
the interpreted fallback with one line where no compiler works. A tiny function keeps each
compilation well under a second; the optimiser's own functions are compared in
tests/test_optimize.py."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import casadi as ca
import numpy as np
import pytest

from robonova.planners import codegen


def tiny(name="tiny_fn", scale=1.0):
    x = ca.SX.sym("x", 3)
    return ca.Function(name, [x], [ca.vertcat(ca.sin(x[0]) * x[1] * scale, x[2] ** 2 + ca.exp(x[0]))])


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv(codegen.CACHE_ENV, str(tmp_path))
    monkeypatch.delenv(codegen.COMPILE_ENV, raising=False)
    monkeypatch.setattr(codegen, "_said", set())
    return tmp_path / "casadi"


def lines():
    out: list[str] = []
    return out, out.append


def entries(root):
    return sorted(p.name for p in root.iterdir()) if root.exists() else []


def test_compiled_function_matches_the_interpreted_one_with_its_jacobian(cache):
    f = tiny()
    said, notify = lines()
    (g,) = codegen.compiled([f], notify=notify)
    assert g.class_name() == "External" and len(said) == 2 and said[0].startswith("compiling")
    rng = np.random.default_rng(3)
    for _ in range(5):
        x = rng.uniform(-2, 2, 3)
        np.testing.assert_allclose(np.array(g(x)), np.array(f(x)), rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(np.array(g.jacobian()(x, g(x))), np.array(f.jacobian()(x, f(x))),
                                   rtol=1e-13, atol=1e-15)
    # derivatives through a map of the external (how the optimiser uses it) match too
    X = ca.MX.sym("X", 3, 4)
    J = ca.Function("J", [X], [ca.jacobian(ca.vec(g.map(4)(X)), ca.vec(X))])
    Jf = ca.Function("Jf", [X], [ca.jacobian(ca.vec(f.map(4)(X)), ca.vec(X))])
    x4 = rng.uniform(-1, 1, (3, 4))
    np.testing.assert_allclose(np.array(J(x4)), np.array(Jf(x4)), rtol=1e-13, atol=1e-15)
    # the second time: loaded, not compiled
    said2, notify2 = lines()
    (g2,) = codegen.compiled([f], notify=notify2)
    assert said2 == [] and g2.class_name() == "External"
    assert len(entries(cache)) == 1


def test_a_different_function_or_tool_is_a_different_entry(cache):
    cc = ("cc", "gcc 1")
    assert codegen.key(tiny(), cc) == codegen.key(tiny(), cc)
    assert codegen.key(tiny(), cc) != codegen.key(tiny(scale=2.0), cc)
    assert codegen.key(tiny(), cc) != codegen.key(tiny(), ("cc", "gcc 2"))


def test_the_key_holds_the_casadi_version(monkeypatch):
    k = codegen.key(tiny(), ("cc", "gcc"))
    monkeypatch.setattr(ca.CasadiMeta, "version", staticmethod(lambda: "0.0.1"))
    assert codegen.key(tiny(), ("cc", "gcc")) != k


@pytest.mark.parametrize("damage", ["library", "record", "key", "missing library"])
def test_a_corrupt_or_stale_entry_is_rebuilt_not_trusted(cache, damage):
    f = tiny()
    codegen.compiled([f], notify=lambda s: None)
    (entry,) = cache.iterdir()
    if damage == "library":
        data = bytearray((entry / "lib.so").read_bytes())
        data[len(data) // 2:len(data) // 2 + 64] = b"\xff" * 64
        (entry / "lib.tmp").write_bytes(bytes(data))  # a new file: the loaded library's pages stay intact
        os.replace(entry / "lib.tmp", entry / "lib.so")
    elif damage == "record":
        (entry / "entry.json").write_text("{not json")
    elif damage == "key":
        record = json.loads((entry / "entry.json").read_text())
        record["key"] = "0" * 64
        (entry / "entry.json").write_text(json.dumps(record))
    else:
        (entry / "lib.so").unlink()
    said, notify = lines()
    (g,) = codegen.compiled([f], notify=notify)
    assert said and said[0].startswith("compiling")
    x = np.array([0.3, -0.7, 1.1])
    np.testing.assert_allclose(np.array(g(x)), np.array(f(x)), rtol=1e-13)
    assert entries(cache) == [entry.name]  # rebuilt in place, nothing left behind


def test_a_library_that_computes_other_values_is_refused(cache, monkeypatch):
    f = tiny()
    codegen.compiled([f], notify=lambda s: None)
    (entry,) = cache.iterdir()
    other = tiny(scale=3.0)  # same name and signature, other values: as if the key collided
    assert codegen._load(entry, other, codegen.key(f, codegen.compiler())) is None
    assert codegen._load(entry, f, codegen.key(f, codegen.compiler())) is not None


def test_two_processes_compiling_the_same_function_install_one_entry(cache):
    script = textwrap.dedent(f"""
        import sys, numpy as np
        sys.path.insert(0, {str(__import__('pathlib').Path(__file__).parent)!r})
        from test_codegen import tiny
        from robonova.planners import codegen
        (g,) = codegen.compiled([tiny("shared_fn")], notify=lambda s: None)
        assert g.class_name() == "External", g.class_name()
        x = np.array([0.1, 0.2, 0.3])
        print(float(np.array(g(x))[0, 0]))
    """)
    procs = [subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True, cwd=cache.parent) for _ in range(3)]
    outs = [p.communicate(timeout=120) for p in procs]
    assert [p.returncode for p in procs] == [0, 0, 0], [o[1] for o in outs]
    expected = float(np.sin(0.1) * 0.2)
    assert all(abs(float(o[0]) - expected) < 1e-15 for o in outs)
    assert len(entries(cache)) == 1 and entries(cache)[0].startswith("shared_fn-")  # no .build- or .trash- left


def test_no_compiler_runs_interpreted_with_one_line(cache, monkeypatch):
    monkeypatch.setenv(codegen.CC_ENV, "/nonexistent/cc")
    said, notify = lines()
    f = tiny()
    assert codegen.compiled([f], notify=notify) == [f]
    assert codegen.compiled([tiny("other_fn")], notify=notify)[0].class_name() == "SXFunction"
    assert len(said) == 1 and "no C compiler" in said[0] and "interpreted" in said[0]
    assert not cache.exists()


def test_a_failing_compiler_runs_interpreted_and_says_why(cache, monkeypatch, tmp_path):
    fake = tmp_path / "fakecc"
    fake.write_text('#!/bin/sh\nif [ "$1" = --version ]; then echo "fakecc 1.0"; exit 0; fi\n'
                    'echo "fatal error: out of cheese" >&2\nexit 1\n')
    fake.chmod(0o755)
    monkeypatch.setenv(codegen.CC_ENV, str(fake))
    said, notify = lines()
    f = tiny()
    assert codegen.compiled([f], notify=notify) == [f]
    assert len(said) == 2 and "out of cheese" in said[1] and "interpreted" in said[1]
    assert entries(cache) == []  # the failed build left nothing


def test_compiling_can_be_switched_off(cache, monkeypatch):
    monkeypatch.setenv(codegen.COMPILE_ENV, "0")
    f = tiny()
    assert codegen.compiled([f], notify=lambda s: pytest.fail(s)) == [f]


def test_memo_builds_once_and_rebuilds_a_corrupt_entry(cache, monkeypatch):
    built = []

    def build(scale=1.0):
        built.append(scale)
        return tiny(scale=scale)

    x = [0.3, -0.7, 1.1]
    first = codegen.memo("tiny_fn", "inputs a", build)
    again = codegen.memo("tiny_fn", "inputs a", build)
    assert built == [1.0]  # the second is read from the cache, not built
    assert np.array_equal(np.asarray(again(x)), np.asarray(first(x)))
    assert again.serialize() == first.serialize()  # the same graph: the compiled key does not change
    # other inputs, another source: another entry, built
    other = codegen.memo("tiny_fn", "inputs b", lambda: build(2.0))
    assert built == [1.0, 2.0] and np.asarray(other(x))[0, 0] == pytest.approx(2 * np.asarray(first(x))[0, 0], rel=1e-12)
    # a corrupt entry (its text no longer matches its sha256) is built again and replaced
    (entry,) = [p for p in (cache / "memo").glob("*.casadi") if p.read_text().split("\n", 1)[1] == first.serialize()]
    digest, text = entry.read_text().split("\n", 1)
    entry.write_text(digest + "\n" + text[: len(text) // 2])  # cut short
    fixed = codegen.memo("tiny_fn", "inputs a", build)
    assert built == [1.0, 2.0, 1.0]
    assert fixed.serialize() == first.serialize() and entry.read_text() == digest + "\n" + text
    # a change of robonova's source is another entry
    monkeypatch.setattr(codegen, "source_hash", lambda: "changed source")
    codegen.memo("tiny_fn", "inputs a", build)
    assert built == [1.0, 2.0, 1.0, 1.0]
