"""A fuzzer of study files: inputs that must be refused before any compute (issue 11, item 4).

    .venv/bin/python bench/fuzz_inputs.py            # counts by outcome and category
    .venv/bin/python bench/fuzz_inputs.py --list     # also one line per bad outcome
    .venv/bin/python bench/fuzz_inputs.py --save     # also bench/results/fuzz.json

Every generated study is invalid (or a resource bomb). Each is written to a file and read by
``load_study`` plus ``preflight_study`` (when the package has it) in a forked child process
with a 2 GB address-space limit and a 10 s alarm, the stage that runs before any compute in
``conductor sweep``. Outcomes:

    refused    one-line UserInputError/ParameterError naming the file (and the field, when the
               case names one): the wanted outcome (for the category ``good``, valid studies
               that must be accepted, this counts an acceptance)
    over-refused  a valid study (category ``good``) was not accepted
    message    refused, but the message has several lines or misses the file or field
    traceback  any other exception
    accepted   the study was accepted (it would start computing)
    hang       the child ran out of time or memory (killed, MemoryError or RecursionError)
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import signal
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BIG = "1" + "0" * 400
NUMERIC_MODEL = ("xi_s", "alpha_1", "alpha_2", "c_d", "k", "gamma", "s", "mu", "f_L", "alpha",
                 "F", "G", "C_L0", "lambda", "beam_modes", "lock_in_mode", "time_scale")
SOLVER_NUMERIC = ("harmonics", "samples", "step_initial", "step_min", "step_max", "max_points",
                  "newton_tol", "newton_max_iter", "floquet_steps", "magnus_order",
                  "core_steps", "bifurcation_tol", "hopf_amplitude", "max_turn_degrees")
NONFINITE = (".nan", ".inf", "-.inf", ".NaN", "+.inf")


def case(category: str, name: str, text: str | bytes, field: str | None = None) -> dict:
    return {"category": category, "name": name, "text": text, "field": field}


def huge_numbers():
    for key in NUMERIC_MODEL:
        yield case("huge", f"model.{key}", f"study: t\nmodel:\n  {key}: {BIG}\n", key)
        yield case("huge", f"sweep.{key}", f"study: t\nsweep:\n  {key}: [1, {BIG}]\n", key)
    for key in SOLVER_NUMERIC:
        yield case("huge", f"solver.{key}", f"study: t\nsolver:\n  {key}: {BIG}\n", key)
    yield case("huge", "omega_s", f"study: t\ncontinuation:\n  omega_s: [300, {BIG}]\n",
               "omega_s")
    yield case("huge", "start", f"study: t\ncontinuation:\n  start_omega_s: [{BIG}]\n",
               "start_omega_s")
    yield case("huge", "damper", f"study: t\nmodel:\n  dampers:\n    - {{k: {BIG}}}\n", "k")
    yield case("huge", "negative", f"study: t\nmodel:\n  c_d: -{BIG}\n", "c_d")


def nonfinite():
    for nf in NONFINITE:
        for key in NUMERIC_MODEL:
            yield case("nonfinite", f"model.{key}={nf}", f"study: t\nmodel:\n  {key}: {nf}\n",
                       key)
        for key in ("xi_s", "beam_modes", "c_d"):
            yield case("nonfinite", f"sweep.{key}={nf}",
                       f"study: t\nsweep:\n  {key}: [1, {nf}]\n", key)
        for key in SOLVER_NUMERIC:
            yield case("nonfinite", f"solver.{key}={nf}", f"study: t\nsolver:\n  {key}: {nf}\n",
                       key)
        yield case("nonfinite", f"omega_s={nf}",
                   f"study: t\ncontinuation:\n  omega_s: [300, {nf}]\n", "omega_s")


def nesting():
    for depth in (200, 1000, 5000, 20000):
        deep = "[" * depth + "]" * depth
        yield case("nesting", f"list{depth}", f"study: t\nmodel:\n  xi_s: {deep}\n", "xi_s")
        yield case("nesting", f"sweep{depth}", f"study: t\nsweep:\n  xi_s: {deep}\n", "xi_s")
        yield case("nesting", f"map{depth}", "study: t\nmodel: " + "{a: " * depth
                   + "1" + "}" * depth + "\n")
        yield case("nesting", f"top{depth}", deep + "\n")


def names():
    yield case("names", "study300", "study: " + "a" * 300 + "\n", "study")
    yield case("names", "study240", "study: " + "a" * 240 + "\n", "study")
    two = "study: t\nmodel:\n  dampers:\n    - {xi_s: 0.05}\n    - {xi_s: 0.95}\nsweep:\n"
    dotted = "".join(f"  dampers.{p}.{k}: [0.{i + 1}234567891]\n" for p in (1, 2)
                     for i, k in enumerate(("xi_s", "alpha_1", "alpha_2", "c_d", "gamma")))
    yield case("names", "label_dotted_keys", two + dotted, "sweep")
    keys = ("xi_s", "alpha_1", "c_d", "gamma", "s", "mu", "f_L", "alpha", "G", "C_L0", "F",
            "lambda", "time_scale")
    lines = "".join(f"  {k}: [0.{i + 1}234567891, 0.{i + 2}234567891]\n"
                    for i, k in enumerate(keys))
    yield case("names", "label_many_keys", "study: t\nsweep:\n" + lines, "sweep")
    for desc in ("$x^$", "$\\frac{1}$", "$\\undefinedmacro$", "$a_{b$", "$\\sqrt[$"):
        yield case("names", f"mathtext {desc}", f"study: t\ndescription: '{desc}'\n",
                   "description")


def good():
    """Valid studies: must be accepted (a fuzzer of refusals must not count over-refusal)."""
    for path in sorted((ROOT / "configs").glob("*.yaml")):
        yield case("good", path.name, path.read_text())
    for desc in ("$$$", "price $5 and $", "$\\omega_s$ sweep", "cost \\$5"):
        yield case("good", f"description {desc}", f"study: t\ndescription: '{desc}'\n")
    two = "study: t\nmodel:\n  dampers:\n    - {xi_s: 0.05}\n    - {xi_s: 0.95}\nsweep:\n"
    yield case("good", "dampers.2.xi_s", two + "  dampers.2.xi_s: [0.9, 0.8]\n")
    yield case("good", "anchors", "study: t\nmodel:\n  dampers:\n    - &d {xi_s: 0.05}\n"
               "    - *d\n")
    yield case("good", "harmonics 40", "study: t\nsolver:\n  harmonics: 40\n")
    yield case("good", "sweep 10x10", "study: t\nsweep:\n  xi_s: ["
               + ", ".join(f"0.0{i}" for i in range(1, 10)) + "]\n  c_d: ["
               + ", ".join(str(10 * i) for i in range(1, 11)) + "]\n")
    yield case("good", "big integer ok", "study: t\nmodel:\n  c_d: 100000000000000000000\n")


def bombs():
    lol = ["a: &a [lol, lol, lol, lol, lol, lol, lol, lol, lol]"]
    for i in range(1, 9):
        prev = "*" + chr(ord("a") + i - 1)
        lol.append(f"{chr(ord('a') + i)}: &{chr(ord('a') + i)} [" + ", ".join([prev] * 9) + "]")
    text = "\n".join(lol) + "\nstudy: t\n"
    yield case("bombs", "billion_laughs", text)
    yield case("bombs", "laughs_in_model", "\n".join(lol[:7]).replace("\n", "\n  ")
               .join(["model:\n  x0: 1\n  ", "\n"]) + "study: t\n")
    # memory and time bombs
    hundred = ", ".join(f"0.{i:03d}" for i in range(1, 101))
    yield case("bombs", "sweep_1e6", f"study: t\nsweep:\n  xi_s: [{hundred}]\n"
               f"  c_d: [{', '.join(str(i) for i in range(1, 101))}]\n"
               f"  k: [{', '.join(str(1000 + i) for i in range(1, 101))}]\n", "sweep")
    yield case("bombs", "sweep_list_1e5", "study: t\nsweep:\n  c_d: ["
               + ", ".join(str(i) for i in range(100000)) + "]\n")
    for h in (300, 1000, 100000):
        yield case("bombs", f"harmonics{h}", f"study: t\nsolver:\n  harmonics: {h}\n",
                   "harmonics")
    yield case("bombs", "samples1e7", "study: t\nsolver:\n  samples: 10000000\n", "samples")
    yield case("bombs", "floquet1e9", "study: t\nsolver:\n  floquet_steps: 1000000000\n",
               "floquet_steps")
    yield case("bombs", "points1e9", "study: t\nsolver:\n  max_points: 1000000000\n",
               "max_points")
    yield case("bombs", "newton1e9", "study: t\nsolver:\n  newton_max_iter: 1000000000\n",
               "newton_max_iter")
    for lo, hi in (("1e-300", "1e-299"), ("1e-12", "1e-11"), ("300", "300.0000000000001"),
                   ("1", "1e300")):
        yield case("bombs", f"omega_s[{lo},{hi}]",
                   f"study: t\ncontinuation:\n  omega_s: [{lo}, {hi}]\n", "omega_s")
    for v in ("1e-12", "1e-300", "1e-9"):
        yield case("bombs", f"alpha_2={v}", f"study: t\nmodel:\n  alpha_2: {v}\n", "alpha_2")
    yield case("bombs", "k=1e300", "study: t\nmodel:\n  k: 1e300\n", "k")
    for n in (100000, 10**7):
        yield case("bombs", f"beam_modes={n}", f"study: t\nmodel:\n  beam_modes: {n}\n",
                   "beam_modes")
    yield case("bombs", "beam_modes_400_digits", f"study: t\nmodel:\n  beam_modes: {BIG}\n",
               "beam_modes")
    yield case("bombs", "big_file", "study: t\ndescription: '" + "x" * 3_000_000 + "'\n")


def solver_inf():
    for key in ("step_max", "newton_tol", "bifurcation_tol", "hopf_amplitude", "step_initial",
                "step_min", "max_turn_degrees"):
        yield case("solver", f"{key}=inf", f"study: t\nsolver:\n  {key}: .inf\n", key)
        yield case("solver", f"{key}=1e308", f"study: t\nsolver:\n  {key}: 1e308\n", key)
    yield case("solver", "newton_tol=0.5", "study: t\nsolver:\n  newton_tol: 0.5\n",
               "newton_tol")
    yield case("solver", "bifurcation_tol=2", "study: t\nsolver:\n  bifurcation_tol: 2\n",
               "bifurcation_tol")


def keys():
    two = "study: t\nmodel:\n  dampers:\n    - {xi_s: 0.05}\n    - {xi_s: 0.95}\nsweep:\n"
    for digit in ("\uff12", "\u0662", "\u00b2", "\u2082", "\u0968", "02", "+2", " 2", "2.0",
                  "-1", "0", "3", BIG):
        yield case("keys", f"dampers.{digit!r}.xi_s", two + f"  'dampers.{digit}.xi_s': [0.1]\n",
                   "sweep")
    yield case("keys", "dampers.2.xi_s.x", two + "  dampers.2.xi_s.x: [0.1]\n", "sweep")
    yield case("keys", "dampers..xi_s", two + "  dampers..xi_s: [0.1]\n", "sweep")
    yield case("keys", "fullwidth_key", "study: t\nmodel:\n  \uff58i_s: 0.1\n", "model")
    yield case("keys", "int_key", "study: t\nmodel:\n  1: 0.1\n", "model")
    yield case("keys", "null_key", "study: t\nmodel:\n  ~: 0.1\n", "model")
    yield case("keys", "list_key", "study: t\nmodel:\n  ? [a]\n  : 1\n", "model")
    yield case("keys", "sweep_dampers", two + "  dampers: [1]\n", "sweep")


def nul_and_bytes():
    yield case("bytes", "nul_value", b"study: t\nmodel:\n  xi_s: 0.1\x00\n")
    yield case("bytes", "nul_key", b"study: t\nmo\x00del:\n  xi_s: 0.1\n")
    yield case("bytes", "nul_name", b"study: 't\x00x'\n")
    yield case("bytes", "nul_only", b"\x00")
    yield case("bytes", "latin1", b"study: t\ndescription: caf\xe9\n")
    yield case("bytes", "control", b"study: t\ndescription: a\x07b\n")
    yield case("bytes", "bom_twice", b"\xef\xbb\xbf\xef\xbb\xbfstudy: t\n")
    yield case("bytes", "tab_indent", b"study: t\nmodel:\n\txi_s: 0.1\n")


def structure():
    for text in ("[]", "[1, 2]", "42", "'text'", "study: t\nmodel: [1]\n",
                 "study: t\nmodel: 3\n", "study: t\nsweep: [xi_s]\n", "study: t\nsolver: [1]\n",
                 "study: t\ncontinuation: 3\n", "study: t\nplot: 1\n", "study: 5\n",
                 "study: t\ndescription: [a]\n", "study: t\nmodel:\n  dampers: {xi_s: 1}\n",
                 "study: t\nmodel:\n  dampers: []\n", "study: t\nmodel:\n  dampers: [1]\n",
                 "study: t\nmodel:\n  xi_s: !!binary aGVsbG8=\n",
                 "study: t\nmodel:\n  xi_s: !!python/object:os.system {}\n",
                 "study: t\nmodel:\n  xi_s: 2001-12-14\n", "study: t\nmodel:\n  xi_s: true\n",
                 "study: t\nmodel:\n  xi_s: 0x10\n", "study: t\nmodel:\n  beam_modes: 1.5\n",
                 "study: t\nmodel:\n  lock_in_mode: 2\n",
                 "study: t\ncontinuation:\n  omega_s: [450, 300]\n",
                 "study: t\ncontinuation:\n  omega_s: [-1, 300]\n",
                 "study: t\ncontinuation:\n  start_omega_s: [500]\n",
                 "study: t\nsweep:\n  xi_s: [0.1, 0.1]\n", "study: t\nsweep:\n  xi_s: [1.5]\n"):
        yield case("structure", text[:40], text)


def windows():
    """Mode windows (beam_modes as a list) and the self-damping term (a mapping or a law name)."""
    m = "study: t\nmodel:\n"
    for name, modes, field in (("decreasing", "[5, 4]", "beam_modes"),
                               ("repeated", "[5, 5]", "beam_modes"),
                               ("empty", "[]", "beam_modes"), ("zero", "[0, 1]", "beam_modes"),
                               ("fraction", "[1.5, 2]", "beam_modes"),
                               ("nested", "[[1], 2]", "beam_modes"),
                               ("text", "[a, b]", "beam_modes"),
                               ("huge_mode", f"[1, {BIG}]", "beam_modes"),
                               ("over_max", "[3999, 4001]", "beam_modes"),
                               ("nan", "[1, .nan]", "beam_modes")):
        yield case("windows", f"beam_modes_{name}", m + f"  beam_modes: {modes}\n", field)
    yield case("windows", "lock_in_outside_window",
               m + "  beam_modes: [3, 4]\n  lock_in_mode: 2\n", "lock_in_mode")
    yield case("windows", "sweep_a_window", "study: t\nsweep:\n  beam_modes: [[1, 2]]\n",
               "sweep")
    term = "{coefficient: 1, exponent_y: 2.5, exponent_f: 5}"
    for name, value, field in (
            ("number", "3", "self_damping"), ("list", "[1, 2]", "self_damping"),
            ("negative", "{coefficient: -1, exponent_y: 2.5, exponent_f: 5}",
             "self_damping.coefficient"),
            ("inf", "{coefficient: .inf, exponent_y: 2.5, exponent_f: 5}",
             "self_damping.coefficient"),
            ("l_below_2", "{coefficient: 1, exponent_y: 1.5, exponent_f: 5}",
             "self_damping.exponent_y"),
            ("missing", "{coefficient: 1, exponent_y: 2.5}", "self_damping.exponent_f"),
            ("unknown_key", "{coefficient: 1, exponent_y: 2.5, exponent_f: 5, n: 2}",
             "self_damping.n"),
            ("text_value", "{coefficient: a, exponent_y: 2.5, exponent_f: 5}",
             "self_damping.coefficient"),
            ("law_without_conductor", "kraus", "self_damping")):
        yield case("windows", f"self_damping_{name}", m + f"  self_damping: {value}\n", field)
    yield case("windows", "sweep_self_damping", m + f"  self_damping: {term}\nsweep:\n"
               "  self_damping: [1, 2]\n", "sweep")


def axis_and_map():
    """Continuation in a model key (continuation: {KEY: [lo, hi], omega_s: V}) and the map:
    block of `conductor map` (issue 15)."""
    c = "study: t\ncontinuation:\n"
    bad = {
        "no fixed omega_s": (c + "  xi_s: [0.1, 0.2]\n", "continuation.omega_s"),
        "omega_s list": (c + "  xi_s: [0.1, 0.2]\n  omega_s: [300, 400]\n",
                         "continuation.omega_s"),
        "omega_s huge": (c + f"  xi_s: [0.1, 0.2]\n  omega_s: {BIG}\n", "continuation.omega_s"),
        "omega_s nan": (c + "  xi_s: [0.1, 0.2]\n  omega_s: .nan\n", "continuation.omega_s"),
        "reversed": (c + "  xi_s: [0.2, 0.1]\n  omega_s: 380\n", "continuation.xi_s"),
        "outside": (c + "  xi_s: [0.1, 2]\n  omega_s: 380\n", "continuation.xi_s"),
        "not continuable": (c + "  beam_modes: [1, 3]\n  omega_s: 380\n",
                            "continuation.beam_modes"),
        "two keys": (c + "  xi_s: [0.1, 0.2]\n  c_d: [1, 2]\n  omega_s: 380\n",
                     "continuation.c_d"),
        "with starts": (c + "  xi_s: [0.1, 0.2]\n  omega_s: 380\n  start_omega_s: [380]\n",
                        "continuation.start_omega_s"),
        "swept too": ("study: t\nsweep:\n  xi_s: [0.1]\ncontinuation:\n  xi_s: [0.1, 0.2]\n"
                      "  omega_s: 380\n", "continuation.xi_s"),
        "map scalar": ("study: t\nmap: 3\n", "map"),
        "map two keys": ("study: t\nmap:\n  xi_s: [0.1, 0.2]\n  c_d: [1, 2]\n", "map"),
        "map time_scale": ("study: t\nmap:\n  time_scale: [1, 2]\n", "map.time_scale"),
        "map nan": ("study: t\nmap:\n  xi_s: [0.1, .nan]\n", "map.xi_s"),
        "map outside": ("study: t\nmap:\n  xi_s: [0, 0.5]\n", "map.xi_s"),
        "map damper index": ("study: t\nmap:\n  dampers.2.c_d: [1, 2]\n", "map.dampers.2.c_d"),
    }
    for name, (text, fld) in bad.items():
        yield case("axis", name, text, fld)
    yield case("good", "continuation in c_d", c + "  c_d: [50, 150]\n  omega_s: 380\n")
    yield case("good", "map dampers.1.k", "study: t\nmap:\n  dampers.1.k: [1.0e4, 2.0e4]\n")


GENERATORS = (good, huge_numbers, nonfinite, nesting, names, bombs, solver_inf, keys, nul_and_bytes,
              structure, windows, axis_and_map)


def all_cases() -> list[dict]:
    return [c for gen in GENERATORS for c in gen()]


def _child(path: str) -> dict:
    from conductor_cli.model.params import ParameterError
    from conductor_cli.study import schema
    from conductor_cli.study.errors import UserInputError

    try:
        study = schema.load_study(path)
        if hasattr(schema, "preflight_study"):
            schema.preflight_study(study)
    except (UserInputError, ParameterError) as err:
        return {"kind": "refused", "message": str(err)}
    except (MemoryError, RecursionError) as err:
        return {"kind": "hang", "message": type(err).__name__}
    except BaseException as err:  # noqa: BLE001 - the fuzzer classifies everything
        return {"kind": "traceback", "message": f"{type(err).__name__}: {err}"[:300]}
    return {"kind": "accepted", "message": ""}


def run_one(path: str, timeout: float = 10.0, memory: int = 2 << 30) -> dict:
    """Run :func:`_child` in a forked process with an alarm and an address-space limit."""
    read_fd, write_fd = os.pipe()
    t0 = time.perf_counter()
    pid = os.fork()
    if pid == 0:  # child
        os.close(read_fd)
        try:
            resource.setrlimit(resource.RLIMIT_AS, (memory, memory))
            signal.alarm(int(timeout))
            out = _child(path)
        except BaseException as err:  # noqa: BLE001
            out = {"kind": "hang", "message": type(err).__name__}
        os.write(write_fd, json.dumps(out).encode()[:60000])
        os._exit(0)
    os.close(write_fd)
    chunks = []
    while chunk := os.read(read_fd, 65536):
        chunks.append(chunk)
    os.close(read_fd)
    _, status = os.waitpid(pid, 0)
    elapsed = time.perf_counter() - t0
    if not chunks:
        return {"kind": "hang", "message": f"killed (status {status})", "seconds": elapsed}
    out = json.loads(b"".join(chunks))
    out["seconds"] = elapsed
    return out


def classify(c: dict, out: dict, path: str) -> str:
    if c["category"] == "good":
        return "refused" if out["kind"] == "accepted" else "over-refused"
    if out["kind"] != "refused":
        return out["kind"]
    msg = out["message"]
    if "\n" in msg or path not in msg:
        return "message"
    if c["field"] and c["field"] not in msg:
        return "message"
    return "refused"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--list", action="store_true", help="print every bad outcome")
    ap.add_argument("--save", action="store_true", help="write bench/results/fuzz.json")
    args = ap.parse_args()
    import conductor_cli.study.schema  # noqa: F401 - loaded once, inherited by the children

    cases = all_cases()
    counts: Counter = Counter()
    by_cat: dict[str, Counter] = {}
    bad = []
    slowest = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        for n, c in enumerate(cases):
            path = os.path.join(tmp, f"case{n:04d}.yaml")
            data = c["text"] if isinstance(c["text"], bytes) else c["text"].encode("utf-8")
            Path(path).write_bytes(data)
            out = run_one(path)
            kind = classify(c, out, path)
            slowest = max(slowest, out["seconds"])
            counts[kind] += 1
            by_cat.setdefault(c["category"], Counter())[kind] += 1
            if kind != "refused":
                bad.append({"category": c["category"], "name": c["name"], "outcome": kind,
                            "message": out["message"].replace(path, "FILE")[:200],
                            "seconds": round(out["seconds"], 2)})
    print(f"{len(cases)} inputs: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items()))
          + f"; slowest {slowest:.2f} s")
    for cat, cnt in by_cat.items():
        print(f"  {cat:<10} " + ", ".join(f"{k} {v}" for k, v in sorted(cnt.items())))
    if args.list:
        for b in bad:
            print(f"{b['outcome']:<9} {b['category']:<9} {b['name']!r:.60} "
                  f"{b['seconds']:.2f}s  {b['message']!r:.150}")
    if args.save:
        (ROOT / "bench" / "results").mkdir(parents=True, exist_ok=True)
        dest = ROOT / "bench" / "results" / "fuzz.json"
        dest.write_text(json.dumps({"inputs": len(cases), "counts": dict(counts),
                                    "by_category": {k: dict(v) for k, v in by_cat.items()},
                                    "bad": bad}, indent=1) + "\n")
        print(f"wrote {dest.relative_to(ROOT)}")
    sys.exit(0)


if __name__ == "__main__":
    main()
