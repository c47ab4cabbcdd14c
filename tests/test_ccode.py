"""The one compile-and-load helper of both compiled paths (the rigid body's terms, an exported controller)."""

from __future__ import annotations

import ctypes
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from flexjoint._ccode import c_double, compiler, load_library
from flexjoint.errors import CompilerError

needs_cc = pytest.mark.skipif(compiler() is None, reason="no C compiler: 'cc' (or $CC) is not on the path")

TWICE = {"twice.c": '#include "twice.h"\nint fj_twice(int x) { return FACTOR * x; }\n', "twice.h": "#define FACTOR 2\n"}


@pytest.fixture
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("FLEXJOINT_CACHE", str(tmp_path / "cache"))
    return tmp_path / "cache"


@needs_cc
def test_a_library_is_built_once_loaded_and_keyed_by_its_sources_and_flags(
    cache: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path, lib = load_library("twice", TWICE, flags=("-std=c99",), failure="twice does not compile")
    assert path.parent == cache and path.name.startswith("twice-") and path.suffix == ".so"
    lib.fj_twice.restype = ctypes.c_int
    assert lib.fj_twice(21) == 42
    monkeypatch.setenv("CC", "no-such-compiler-here")  # cached: no compiler needed
    assert load_library("twice", TWICE, flags=("-std=c99",), failure="")[0] == path
    monkeypatch.delenv("CC")
    other_header = {**TWICE, "twice.h": "#define FACTOR 3\n"}  # a header is a source too
    assert load_library("twice", other_header, flags=("-std=c99",), failure="")[0] != path
    assert load_library("twice", TWICE, flags=("-std=c99", "-O2"), failure="")[0] != path
    assert sorted(p.name for p in cache.iterdir()) == sorted(p.name for p in cache.glob("twice-*.so"))  # no leftovers


@needs_cc
def test_with_a_key_the_sources_are_made_only_when_not_cached(cache: Path) -> None:
    made = []

    def sources() -> dict[str, str]:
        made.append(1)
        return TWICE

    first = load_library("keyed", sources, flags=(), failure="", key=b"twice, factor 2")[0]
    second = load_library("keyed", sources, flags=(), failure="", key=b"twice, factor 2")[0]
    assert first == second and made == [1]


@needs_cc
def test_code_that_does_not_compile_is_named_with_the_compilers_first_lines(cache: Path) -> None:
    broken = {"broken.c": "int fj_broken(void) { return }\n" * 20}
    with pytest.raises(CompilerError, match=r"^the thing does not compile:\nbroken.c") as err:
        load_library("broken", broken, flags=("-std=c99",), failure="the thing does not compile")
    assert len(str(err.value).splitlines()) <= 1 + 8
    assert not cache.exists() or not list(cache.iterdir())  # nothing half-built


def test_without_a_compiler_the_error_says_which_one_was_looked_for(
    cache: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("CC", "no-such-compiler-here")
    with pytest.raises(CompilerError, match=r"^no C compiler: 'no-such-compiler-here' is not on the path \(set CC or "
                       r"install one\)$"):  # fmt: skip
        load_library("twice", TWICE, flags=(), failure="")


@given(st.floats(allow_nan=False, allow_infinity=False))
def test_a_c_double_literal_reads_back_to_the_same_double(x: float) -> None:
    text = c_double(x)
    assert float(text) == x and any(ch in text for ch in ".en")
