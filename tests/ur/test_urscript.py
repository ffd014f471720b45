"""The emulator's URScript compiler and interpreter: the control script compiles, bad
programs are refused with the line, and the runtime follows URScript's threads and scoping."""

from __future__ import annotations

from collections.abc import Generator

import pytest

from hardware.ur.emulator.interpreter import REQUIRED, Builtin, Interpreter
from hardware.ur.emulator.urscript import ScriptCompileError, compile_program
from hardware.ur.script import render


def _host() -> tuple[dict[str, Builtin], list[str]]:
    log: list[str] = []

    def sync() -> Generator[None, None, None]:
        yield

    table = {"sync": Builtin(sync, (), True), "textmsg": Builtin(lambda s, t: log.append(f"{s}{t}"),
                                                                  (("s1", REQUIRED), ("s2", "")))}
    return table, log


def run(text: str, cycles: int = 20) -> tuple[Interpreter, list[str]]:
    table, log = _host()
    interp = Interpreter(compile_program(text, frozenset(table)), table)
    for _ in range(cycles):
        interp.cycle()
    return interp, log


def test_the_control_script_compiles_with_the_emulators_builtins():
    from hardware.ur.emulator.builtins import RobotBuiltins

    table = RobotBuiltins(object()).table  # type: ignore[arg-type]  # the table needs no controller to exist
    program = compile_program(render("192.168.1.20", 50002), frozenset(table))
    Interpreter(program, table)  # every call fits its built-in's signature
    assert program.name == "chargehand_control"
    assert {"move_thread", "guard_thread", "start_motion"} <= set(program.functions)


@pytest.mark.parametrize(("text", "line", "words"), [
    ("def p():\n  x = [1, 2\nend\n", 2, "syntax error"),
    ("def p():\n  sync()\n  foo(1)\nend\n", 3, "unknown function 'foo'"),
    ("def p():\n  if True:\n    sync()\nend\n", 0, "syntax error"),
    ("def p():\n  run nothing()\nend\n", 2, "no thread called 'nothing'"),
])
def test_a_bad_program_is_refused_with_its_line(text: str, line: int, words: str):
    table, _ = _host()
    with pytest.raises(ScriptCompileError) as err:
        compile_program(text, frozenset(table))
    assert words in str(err.value)
    if line:
        assert err.value.line == line


def test_threads_run_each_cycle_and_kill_stops_them():
    text = ("def p():\n  global n = 0\n  thread counter():\n    while True:\n      n = n + 1\n      sync()\n"
            "    end\n  end\n  h = run counter()\n  sync()\n  sync()\n  kill h\n  sync()\n  sync()\n"
            "  textmsg(\"n=\", n)\nend\n")
    interp, log = run(text, 10)
    assert interp.finished and interp.error is None
    assert log == ["n=2"]  # it ran in the cycle it started and the next; killed before the third


def test_assignment_in_a_function_changes_the_global_unless_local():
    text = ("def p():\n  x = 1\n  y = 1\n  def f(a):\n    x = a\n    local y = 5\n    return y\n  end\n"
            "  z = f(7)\n  textmsg(x, y)\n  textmsg(\"z\", z)\nend\n")
    _, log = run(text)
    assert log == ["71", "z5"]


def test_a_loop_that_never_consumes_time_is_a_runtime_error():
    interp, _ = run("def p():\n  while True:\n    x = 1\n  end\nend\n", 2)
    assert interp.finished and interp.error is not None and "infinite loop" in str(interp.error)


def test_runtime_errors_stop_the_program_with_the_line():
    interp, _ = run("def p():\n  a = [1, 2]\n  sync()\n  b = a[5]\nend\n")
    assert interp.error is not None and "line 4" in str(interp.error) and "out of bounds" in str(interp.error)


def test_vectors_and_poses():
    text = ("def p():\n  a = [1.0, 2.0] * 2\n  b = a + [1, 1]\n  q = p[0.1, 0, 0.5, 0, 3.14, 0]\n"
            "  textmsg(b[1], q[2])\nend\n")
    _, log = run(text)
    assert log == ["5.00.5"]  # b[1] = 2*2 + 1 = 5.0 (a float), q[2] = 0.5
