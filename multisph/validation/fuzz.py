"""A seeded fuzzer of scene files: mutations of the example scenes through the ``multisph`` CLI.

Each mutation changes one to three things in an example scene (a value's type, a huge, tiny,
negative or non-finite number, a vector of the wrong length, an unknown key or value, a
deleted required key, a hostile string, a mesh file of junk, non-UTF-8 bytes...), writes it,
and calls :func:`multisph.cli.main` in-process with ``info`` (and, for some, ``run``). The CLI
may accept the scene or refuse it, but only as it promises: exit status 0, 1, 2 or 3, stderr
of ``multisph: note:`` and ``multisph: warning:`` lines and at most one ``multisph: error:``
line that names a key
(or a line of the file), within a time bound, writing nothing outside the output folder.

>>> problems = fuzz(seed=1, count=50, run_count=2)   # doctest: +SKIP
>>> problems   # [] when every mutation was handled cleanly
"""

from __future__ import annotations

import contextlib
import copy
import io
import math
import os
import random
import re
import signal
import tempfile
import threading
import time
import tomllib
import traceback
from pathlib import Path
from typing import Any

from multisph.validation.case import CaseResult, Figure, case

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"

# Examples are coarsened to at most this many particles before mutating, so a mutation's
# ``info`` takes a fraction of a second.
_SMALL_SCENE = 1000
# A refusal names a key ("[time] dt = ...", "name = ...", "[[boundaries]] #2 ..."), a line
# of the file, a missing section or a command-line option.
_NAMES_A_KEY = re.compile(r"\[{1,2}\w+\]{1,2}|\b\w+ = |\bline \d+|\bsection\b|--\w+|"
                          r"\b\w+ is missing")
_EXIT_CODES = (0, 1, 2, 3)
# a mutation may take this many times the slowest unmutated scene's info before it counts as a
# hang (the bound follows the machine's load)
LOAD_MARGIN = 30.0

_WEIRD_NUMBERS = (0, -1, 1, 2, 3, -0.0, 1e-300, -1e-300, 1e300, -1e300, 1e-30, 1e30, 1e7, 1e-7,
                  1e5, -1e5, 2**31, 2**63 - 1, -(2**63), float("nan"), float("inf"),
                  float("-inf"), 0.5, 7.0, 1e-12)
_WEIRD_STRINGS = ("", " ", "../../etc/passwd", "../outside.obj", "a\x00b", "line\nbreak",
                  "tab\there", "é", "\u202e", "x" * 5000, "none", "dfsph", "box", "sphere",
                  "mesh", "lattice", "../", "/", ".", "/dev/zero", "C:\\x", "\x7f")


class _Timeout(BaseException):
    """Raised by the alarm of a mutation that ran past its time bound (a BaseException, so
    that nothing in the CLI can take it for one of its own errors)."""


# --------------------------------------------------------------------------- TOML writer
def _key(key: str) -> str:
    return key if re.fullmatch(r"[A-Za-z0-9_-]+", key) else _string(key)


def _string(text: str) -> str:
    out = []
    for c in text:
        if c in '"\\':
            out.append("\\" + c)
        elif ord(c) < 32 or ord(c) == 127:
            out.append(f"\\u{ord(c):04x}")
        else:
            out.append(c)
    return '"' + "".join(out) + '"'


def _value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return _string(value)
    if isinstance(value, list):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(v)}" for k, v in value.items()) + "}"
    raise TypeError(type(value))


def to_toml(data: dict) -> str:
    """TOML text of a scene dict: top-level values, then tables, then arrays of tables."""
    lines = []
    tables = []
    for key, value in data.items():
        if isinstance(value, dict):
            tables.append(f"[{_key(key)}]")
            tables += [f"{_key(k)} = {_value(v)}" for k, v in value.items()]
        elif (isinstance(value, list) and value
              and all(isinstance(v, dict) for v in value)):
            for item in value:
                tables.append(f"[[{_key(key)}]]")
                tables += [f"{_key(k)} = {_value(v)}" for k, v in item.items()]
        else:
            lines.append(f"{_key(key)} = {_value(value)}")
    return "\n".join(lines + tables) + "\n"


# ------------------------------------------------------------------------------ mutations
def _base_scenes() -> list[tuple[str, dict]]:
    """The example scenes, each coarsened (larger particle radius) to a small particle count."""
    from multisph.runner import estimate
    from multisph.scene import Scene, SceneError

    scenes = []
    for path in sorted(EXAMPLES.glob("*.toml")):
        data = tomllib.loads(path.read_text(encoding="utf-8"))
        for entry in data.get("boundaries", []):  # the mutations are written elsewhere
            if "file" in entry and not Path(entry["file"]).is_absolute():
                entry["file"] = str(path.parent / entry["file"])
        for _ in range(8):
            try:
                est = estimate(Scene.from_dict(data, source=str(path), base_dir=path.parent))
            except SceneError:
                break
            if est.fluid + est.boundary <= _SMALL_SCENE:
                scenes.append((path.stem, data))
                break
            data = copy.deepcopy(data)
            data["simulation"]["particle_radius"] *= 2.0
    return scenes


def _leaves(node: Any, path: tuple = ()) -> list[tuple]:
    """Paths to every value of a scene dict (tables, arrays and their entries too)."""
    out = [path] if path else []
    if isinstance(node, dict):
        for key, value in node.items():
            out += _leaves(value, path + (key,))
    elif isinstance(node, list):
        for i, value in enumerate(node):
            out += _leaves(value, path + (i,))
    return out


def _get(data, path):
    for step in path:
        data = data[step]
    return data


def _weird_value(rng: random.Random, old: Any) -> Any:
    roll = rng.random()
    if roll < 0.35:
        return rng.choice(_WEIRD_NUMBERS)
    if roll < 0.5 and isinstance(old, int | float) and not isinstance(old, bool):
        scaled = old * 10.0 ** rng.randint(-40, 40)
        return scaled if rng.random() < 0.5 else -scaled
    if roll < 0.65:
        return rng.choice(_WEIRD_STRINGS)
    if roll < 0.75:
        return rng.choice([True, False])
    if roll < 0.9:
        length = rng.choice([0, 1, 2, 3, 4])
        return [rng.choice(_WEIRD_NUMBERS + (True, "x")) for _ in range(length)]
    return rng.choice([{}, {"unknown": 1}, [{}], [{"a": 1}], [[1, 2], [3]]])


def _mutate_dict(rng: random.Random, data: dict, case_dir: Path) -> str:
    """Change ``data`` in place; return what was done."""
    leaves = _leaves(data)
    kind = rng.choice(("value", "value", "value", "delete", "unknown key", "vector",
                       "section", "entry", "mesh"))
    if kind == "value" and leaves:
        path = rng.choice(leaves)
        parent = _get(data, path[:-1])
        parent[path[-1]] = _weird_value(rng, parent[path[-1]])
        return f"set {path} = {parent[path[-1]]!r:.60}"
    if kind == "delete" and leaves:
        path = rng.choice(leaves)
        del _get(data, path[:-1])[path[-1]]
        return f"deleted {path}"
    if kind == "unknown key":
        tables = [p for p in [()] + leaves if isinstance(_get(data, p), dict)]
        path = rng.choice(tables)
        _get(data, path)[rng.choice(("bogus", "Name", "dimension ", "é"))] = 1
        return f"unknown key in {path}"
    if kind == "vector":
        vectors = [p for p in leaves if isinstance(_get(data, p), list)
                   and all(isinstance(v, int | float) for v in _get(data, p))]
        if vectors:
            path = rng.choice(vectors)
            vector = _get(data, path)
            vector[:] = rng.choice([vector[:-1], vector + [0.0], [],
                                    [rng.choice(_WEIRD_NUMBERS) for _ in vector]])
            return f"vector {path} = {vector!r:.60}"
    if kind == "section":
        key = rng.choice(("simulation", "time", "pressure", "output", "materials",
                          "fluid_blocks", "boundaries", "emitters", "name", "viscosity"))
        data[key] = _weird_value(rng, data.get(key))
        return f"section {key} = {data[key]!r:.60}"
    if kind == "entry":
        key = rng.choice(("materials", "fluid_blocks", "boundaries", "emitters", "interfaces"))
        items = data.get(key)
        if isinstance(items, list) and items:
            if rng.random() < 0.5:
                items.append(copy.deepcopy(rng.choice(items)))
                return f"duplicated an entry of {key}"
            items.pop(rng.randrange(len(items)))
            return f"removed an entry of {key}"
    if kind == "mesh":
        name, content = rng.choice((
            ("junk.stl", bytes(rng.randrange(256) for _ in range(300))),
            ("short.stl", b"\x00" * 80 + b"\xff\xff\xff\x7f" + b"\x00" * 20),
            ("empty.obj", b""),
            ("nothing.obj", b"# no faces\nv 0 0 0\n"),
            ("mesh.xyz", b"1 2 3\n"),
            ("mesh.unknown", b"solid x\nendsolid x\n"),
            ("mesh.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"),
            ("nan.obj", b"v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"),
        ))
        (case_dir / name).write_bytes(content)
        data.setdefault("simulation", {})
        if isinstance(data["simulation"], dict):
            data["simulation"]["dimension"] = 3
        boundaries = data.get("boundaries")
        if not isinstance(boundaries, list):
            boundaries = data["boundaries"] = []
        boundaries.append({"type": "mesh", "file": rng.choice((name, "../" + name, name + "/"))})
        return f"mesh boundary {name}"
    return "unchanged"


def _mutate_bytes(rng: random.Random, text: str) -> tuple[bytes, str]:
    raw = text.encode("utf-8")
    roll = rng.random()
    if roll < 0.3:
        at = rng.randrange(len(raw) + 1)
        return raw[:at] + "é".encode("latin-1") + raw[at:], "a Latin-1 byte"
    if roll < 0.45:
        return text.encode("utf-16"), "UTF-16"
    if roll < 0.6:
        return raw[:rng.randrange(len(raw) + 1)], "truncated"
    if roll < 0.75:
        at = rng.randrange(len(raw) + 1)
        return raw[:at] + b"\x00" + raw[at:], "a NUL byte"
    if roll < 0.9:
        return bytes(rng.randrange(256) for _ in range(rng.randrange(1, 2000))), "junk bytes"
    at = rng.randrange(len(raw) + 1)
    return raw[:at] + b"\xed\xa0\x80" + raw[at:], "a surrogate"


# -------------------------------------------------------------------------------- checks
@contextlib.contextmanager
def _time_bound(seconds: float):
    """Raise _Timeout in the body after ``seconds`` (main thread with SIGALRM only)."""
    usable = (hasattr(signal, "setitimer")
              and threading.current_thread() is threading.main_thread())
    if not usable:
        yield
        return

    def expire(signum, frame):
        raise _Timeout

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)


def _files(root: Path, skip: Path | None = None) -> set[Path]:
    found = set()
    for directory, dirs, names in os.walk(root):
        if skip is not None and Path(directory) == skip:
            dirs[:] = []
            continue
        found.update(Path(directory) / n for n in names)
        found.update(Path(directory) / d for d in dirs if skip is None
                     or Path(directory) / d != skip)
    return found


def _call(argv: list[str], bound: float) -> tuple[int | None, str, str, str | None]:
    """(exit status, stdout, stderr, problem) of ``main(argv)``."""
    from multisph import cli

    out, err = io.StringIO(), io.StringIO()
    start = time.perf_counter()
    try:
        with _time_bound(bound), contextlib.redirect_stdout(out), \
                contextlib.redirect_stderr(err):
            code = cli.main(argv)
    except _Timeout:
        return None, out.getvalue(), err.getvalue(), f"no answer within {bound:g} s"
    except BaseException as exc:  # anything escaping main is a problem
        last = traceback.format_exception_only(type(exc), exc)[-1].strip()
        where = traceback.extract_tb(exc.__traceback__)[-1]
        return None, out.getvalue(), err.getvalue(), (
            f"{last} escaped main (at {Path(where.filename).name}:{where.lineno})")
    elapsed = time.perf_counter() - start
    if elapsed > bound:  # without SIGALRM (not the main thread), measured afterwards
        return code, out.getvalue(), err.getvalue(), f"took {elapsed:.1f} s (> {bound:g} s)"
    return code, out.getvalue(), err.getvalue(), None


def _check_answer(code: int, err: str, scene: Path) -> str | None:
    if code not in _EXIT_CODES:
        return f"exit status {code}"
    lines = err.splitlines()
    errors = [line for line in lines if line.startswith("multisph: error: ")]
    others = [line for line in lines if not line.startswith(("multisph: error: ",
                                                              "multisph: warning: ",
                                                              "multisph: note: "))]
    if others:
        return (f"stderr line that is neither a note, a warning nor an error: "
                f"{others[0][:120]!r}")
    if code == 0 and errors:
        return "exit status 0 with an error line"
    if code != 0 and len(errors) != 1:
        return f"exit status {code} with {len(errors)} error lines"
    if code == 2:
        message = errors[0]
        if str(scene) not in message:
            return f"refusal does not name the scene file: {message[:200]!r}"
        if not _NAMES_A_KEY.search(message.replace(str(scene), "")):
            return f"refusal names no key: {message[:200]!r}"
    return None


def _warm_up(bases, folder: Path, run: bool) -> tuple[list[str], float]:
    """``info`` of every unmutated base scene (and one short run): the first call of each
    compiled function loads it from Numba's cache (or compiles it), which is not the
    mutation's time. Problems here are problems of the examples themselves. Also returns the
    longest second ``info`` of a base scene (compiled by then): this machine's speed now."""
    folder.mkdir(parents=True, exist_ok=True)
    problems = []
    slowest = 0.0
    for name, data in bases:
        scene = folder / f"{name}.toml"
        scene.write_text(to_toml(data), encoding="utf-8")
        code, _, err, problem = _call(["info", str(scene)], 600.0)
        if problem or code != 0:
            problems.append(f"warm-up {name}: {problem or err.strip()[:300]}")
            continue
        start = time.perf_counter()
        _call(["info", str(scene)], 600.0)
        slowest = max(slowest, time.perf_counter() - start)
    if run and bases:
        name, _ = bases[0]
        code, _, err, problem = _call(["run", str(folder / f"{name}.toml"), "--until", "0.002",
                                       "--no-progress", "--out", str(folder / "out")], 600.0)
        if problem or code != 0:
            problems.append(f"warm-up run {name}: {problem or err.strip()[:300]}")
    return problems, slowest


def fuzz(seed: int, count: int, run_count: int = 0, workdir: str | Path | None = None,
         time_bound: float = 30.0, memory_limit: float = 2.0 * 1024**3) -> list[str]:
    """Mutate the example scenes ``count`` times (reproducibly from ``seed``) and feed each to
    ``multisph info``; the first ``run_count`` that ``info`` accepts also go through
    ``multisph run --until 0.002 --no-progress --out <folder>``.

    Returns the problems found, one line each (empty: none): a traceback escaping ``main``, no
    answer within ``time_bound`` seconds (or ``LOAD_MARGIN`` times the slowest unmutated
    scene's, if longer: a loaded machine), an unexpected exit status, stderr that is not
    warning lines and one error line, a refusal (exit 2) that does not name the scene file and
    a key, a file written outside the run's output folder. ``workdir``: where the mutated scenes
    and runs go (default: a temporary folder, removed after). ``memory_limit``: the CLI is told
    to refuse scenes that need more bytes than this (in place of the machine's available
    memory), so that a scene the estimate lets through cannot take the machine down.

    Call it from the main thread: the time bound is a SIGALRM timer there (elsewhere the time
    is only measured, after the call returns).
    """
    from multisph.running import resources

    rng = random.Random(seed)
    problems: list[str] = []
    bases = _base_scenes()
    previous_limit = resources.MEMORY_LIMIT
    resources.MEMORY_LIMIT = memory_limit
    cwd = Path.cwd()
    cwd_before = set(os.listdir(cwd))
    with contextlib.ExitStack() as stack:
        if workdir is None:
            workdir = stack.enter_context(tempfile.TemporaryDirectory(prefix="multisph-fuzz-"))
        workdir = Path(workdir)
        workdir.mkdir(parents=True, exist_ok=True)
        stack.callback(setattr, resources, "MEMORY_LIMIT", previous_limit)
        found, slowest = _warm_up(bases, workdir / f"warm_up_{seed}", run_count > 0)
        problems += found
        # a loaded machine answers slower: the bound grows with the base scenes' own time
        time_bound = max(time_bound, LOAD_MARGIN * slowest)
        runs = 0
        for index in range(count):
            name, base = bases[rng.randrange(len(bases))]
            case_dir = workdir / f"case_{seed}_{index:05d}"
            case_dir.mkdir(parents=True, exist_ok=True)
            data = copy.deepcopy(base)
            done = [_mutate_dict(rng, data, case_dir) for _ in range(rng.choice((1, 1, 2, 3)))]
            raw = to_toml(data).encode("utf-8")
            if rng.random() < 0.1:
                raw, what = _mutate_bytes(rng, to_toml(data))
                done.append(what)
            scene = case_dir / "scene.toml"
            scene.write_bytes(raw)
            label = f"seed {seed} #{index} ({name}: {'; '.join(done)})"
            before = _files(case_dir)
            code, _, err, problem = _call(["info", str(scene)], time_bound)
            problem = problem or _check_answer(code, err, scene)
            if problem is None and _files(case_dir) != before:
                problem = "info wrote files: " + ", ".join(
                    sorted(p.name for p in _files(case_dir) - before))
            if problem is None and code == 0 and runs < run_count:
                runs += 1
                out_dir = case_dir / "out"
                code, _, err, problem = _call(["run", str(scene), "--until", "0.002",
                                               "--no-progress", "--out", str(out_dir)],
                                              time_bound)
                problem = problem or _check_answer(code, err, scene)
                outside = _files(case_dir, skip=out_dir) - before - {out_dir}
                if problem is None and outside:
                    problem = "run wrote outside its output folder: " + ", ".join(
                        sorted(str(p) for p in outside))
            if problem is not None:
                problems.append(f"{label}: {problem}")
    new_in_cwd = set(os.listdir(cwd)) - cwd_before - {workdir.name}
    if new_in_cwd:
        problems.append(f"seed {seed}: files written in the current folder {cwd}: "
                        + ", ".join(sorted(new_in_cwd)))
    return problems


@case("fuzz", "Scene fuzzing: malformed scenes are refused cleanly",
      "mutations of examples/*.toml through 'multisph info' and 'multisph run'",
      expected_seconds=240.0, quick_seconds=10.0)
def run_case(quick: bool) -> CaseResult:
    count, runs = (300, 10) if quick else (3000, 100)
    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="multisph-fuzz-") as tmp:
        problems = fuzz(seed=7, count=count, run_count=runs, workdir=tmp)
    return CaseResult(
        [Figure("problems (traceback, hang, stray file, refusal without a key)",
                len(problems), 0, "<=", note="; ".join(problems[:3])[:300]),
         Figure("run time", time.perf_counter() - start, unit="s")],
        setup=f"seed 7, {count} mutations through info, {runs} of them through run "
              "--until 0.002")

