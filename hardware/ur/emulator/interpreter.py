"""Executes a compiled URScript program, one controller cycle at a time.

Threads are Python generators scheduled cooperatively, as the controller schedules URScript
threads: each cycle every live thread runs, in start order (the main program first), until it
executes something that consumes time (``sync()``, a motion, a socket read that waits); then
the next thread runs. Built-ins come from the host (:class:`Builtin`): plain ones return a
value, blocking ones are generators that yield once per cycle they wait.

Scoping follows URScript: variables of the program body are global; inside a function or
thread an assignment changes a global of that name unless the name is a parameter or declared
``local``; otherwise it creates a local. A thread that runs ``MAX_STEPS`` statements without
consuming time is an infinite loop: a runtime error stops the program.
"""

from __future__ import annotations

from collections.abc import Callable, Generator, Mapping
from dataclasses import dataclass
from typing import Any

from hardware.errors import HardwareError
from hardware.ur.emulator import urscript as ast
from hardware.ur.emulator.urscript import ScriptCompileError

MAX_STEPS = 100_000


class ScriptRuntimeError(HardwareError):
    """A runtime exception: the program stops (``line`` 1-based, 0 if unknown)."""

    def __init__(self, message: str, line: int = 0) -> None:
        super().__init__(f"runtime error: line {line}: {message}" if line else f"runtime error: {message}")
        self.line, self.reason = line, message


class Pose(list[float]):
    """A URScript pose ``p[x, y, z, rx, ry, rz]`` (metres, rotation vector in rad)."""


@dataclass(frozen=True)
class Builtin:
    """A host function: ``params`` are (name, default) pairs (``REQUIRED`` for none);
    ``blocking`` ones are generator functions that yield once per cycle they wait."""

    fn: Callable[..., Any]
    params: tuple[tuple[str, Any], ...]
    blocking: bool = False


REQUIRED = object()


class _Halt(Exception):
    pass


class _Return(Exception):
    def __init__(self, value: Any) -> None:
        self.value = value


class _Break(Exception):
    pass


class _Continue(Exception):
    pass


class _Frame:
    __slots__ = ("declared", "locals")

    def __init__(self, locals_: dict[str, Any] | None, declared: set[str] | frozenset[str]) -> None:
        self.locals = locals_
        self.declared = declared


class _Thread:
    def __init__(self, tid: int, name: str, gen: Generator[None, None, Any]) -> None:
        self.tid, self.name, self.gen, self.alive = tid, name, gen, True


class Interpreter:
    """Runs ``program`` with the host's ``builtins``; :meth:`cycle` runs one controller cycle.

    Raises ScriptCompileError at construction for calls whose arguments do not fit a
    built-in's signature. ``on_thread_end(tid)`` is called when a thread ends or is killed.
    """

    def __init__(self, program: ast.Program, builtins: Mapping[str, Builtin],
                 on_thread_end: Callable[[int], None] = lambda tid: None) -> None:
        self.program = program
        self.builtins = builtins
        self.on_thread_end = on_thread_end
        self.globals: dict[str, Any] = {}
        self.threads: list[_Thread] = []
        self.current_tid = 0
        self.finished = False
        self.error: ScriptRuntimeError | None = None
        self._next_tid = 1
        self._steps = 0
        self._blocking: dict[int, bool] = {}
        self._analyse()
        main = self._exec_body(program.main.body, _Frame(None, frozenset()))
        self.threads.append(_Thread(self._new_tid(), program.name, main))

    # ------------------------------------------------------------------ analysis
    def _analyse(self) -> None:
        funcs = self.program.functions
        for node in ast._walk([self.program.main.body] + [f.body for f in funcs.values()]):
            if isinstance(node, ast.Call) and node.name in self.builtins and node.name not in funcs:
                names = [p for p, _ in self.builtins[node.name].params]
                required = sum(1 for _, d in self.builtins[node.name].params if d is REQUIRED)
                bad = [k for k in node.kwargs if k not in names]
                if bad or len(node.args) > len(names):
                    raise ScriptCompileError(f"{node.name}(): unexpected argument {bad[0] if bad else 'count'}; "
                                             f"takes {', '.join(names)}", node.line)
                given = set(names[:len(node.args)]) | set(node.kwargs)
                if any(n not in given for n in names[:required]):
                    raise ScriptCompileError(f"{node.name}(): missing arguments; takes {', '.join(names)}",
                                             node.line)
            if isinstance(node, ast.Call) and node.name in funcs:
                params = funcs[node.name].params
                if len(node.args) > len(params) or any(k not in {p for p, _ in params} for k in node.kwargs):
                    raise ScriptCompileError(f"{node.name}(): arguments do not match its parameters", node.line)
        # a function blocks if its body calls something that blocks (fixed point)
        blocking = {n for n, f in funcs.items() if f.thread}
        changed = True
        while changed:
            changed = False
            for name, f in funcs.items():
                if name not in blocking and self._body_blocks(f.body, blocking):
                    blocking.add(name)
                    changed = True
        self._blocking_funcs = blocking

    def _body_blocks(self, body: Any, blocking: set[str]) -> bool:
        for node in ast._walk(body):
            if isinstance(node, ast.Call) and (node.name in blocking or (
                    node.name in self.builtins and self.builtins[node.name].blocking)):
                return True
            if isinstance(node, ast.Simple) and node.kind == "join":
                return True
        return False

    def _blocks(self, expr: Any) -> bool:
        key = id(expr)
        hit = self._blocking.get(key)
        if hit is None:
            hit = self._body_blocks(expr, self._blocking_funcs) or any(
                isinstance(n, ast.Call) and n.name in self.program.functions for n in ast._walk(expr))
            self._blocking[key] = hit
        return hit

    # ------------------------------------------------------------------ scheduling
    def _new_tid(self) -> int:
        tid = self._next_tid
        self._next_tid += 1
        return tid

    @property
    def running(self) -> bool:
        return not self.finished

    def cycle(self) -> None:
        """Run every live thread until it consumes time (one controller cycle). After a
        halt, the end of the main program or a runtime error, ``finished`` is True."""
        if self.finished:
            return
        i = 0
        while i < len(self.threads):  # threads started this cycle run this cycle too
            th = self.threads[i]
            i += 1
            if not th.alive:
                continue
            self.current_tid = th.tid
            self._steps = 0
            try:
                next(th.gen)
            except StopIteration:
                self._end_thread(th)
                if th is self.threads[0]:
                    self._finish()
                    return
            except _Halt:
                self._end_thread(th)
                self._finish()
                return
            except ScriptRuntimeError as exc:
                self._end_thread(th)
                self._finish(exc)
                return
            except (ArithmeticError, TypeError, ValueError, IndexError, KeyError) as exc:
                self._end_thread(th)
                self._finish(ScriptRuntimeError(f"{type(exc).__name__}: {exc}"))
                return
        self.threads = [t for t in self.threads if t.alive]
        self.current_tid = 0

    def stop(self) -> None:
        """Stop the program now (a new program, the stop button, a protective stop)."""
        self._finish()

    def _finish(self, error: ScriptRuntimeError | None = None) -> None:
        for th in self.threads:
            if th.alive:
                th.gen.close()
                self._end_thread(th)
        self.finished = True
        self.error = error

    def _end_thread(self, th: _Thread) -> None:
        if th.alive:
            th.alive = False
            self.on_thread_end(th.tid)

    def _kill(self, handle: Any) -> None:
        for th in self.threads:
            if th.tid == handle and th.alive and th.tid != self.threads[0].tid:
                if th.tid == self.current_tid:
                    raise ScriptRuntimeError("a thread cannot kill itself")
                th.gen.close()
                self._end_thread(th)

    # ------------------------------------------------------------------ statements
    def _exec_body(self, body: list[Any], frame: _Frame) -> Generator[None, None, Any]:
        try:
            yield from self._exec(body, frame)
        except _Return as ret:
            return ret.value
        return None

    def _exec(self, body: list[Any], frame: _Frame) -> Generator[None, None, None]:
        for stmt in body:
            self._steps += 1
            if self._steps > MAX_STEPS:
                raise ScriptRuntimeError("infinite loop: a thread ran without consuming time", stmt.line)
            kind = type(stmt)
            if kind is ast.Assign:
                value = (yield from self._eval_g(stmt.value, frame)) if self._blocks(stmt.value) \
                    else self._eval(stmt.value, frame)
                self._assign(stmt, value, frame)
            elif kind is ast.ExprStmt:
                if self._blocks(stmt.expr):
                    yield from self._eval_g(stmt.expr, frame)
                else:
                    self._eval(stmt.expr, frame)
            elif kind is ast.If:
                for cond, block in stmt.branches:
                    test = (yield from self._eval_g(cond, frame)) if self._blocks(cond) else self._eval(cond, frame)
                    if self._truth(test, stmt.line):
                        yield from self._exec(block, frame)
                        break
                else:
                    yield from self._exec(stmt.orelse, frame)
            elif kind is ast.While:
                while True:
                    test = (yield from self._eval_g(stmt.cond, frame)) if self._blocks(stmt.cond) \
                        else self._eval(stmt.cond, frame)
                    if not self._truth(test, stmt.line):
                        break
                    self._steps += 1
                    if self._steps > MAX_STEPS:
                        raise ScriptRuntimeError("infinite loop: a thread ran without consuming time", stmt.line)
                    try:
                        yield from self._exec(stmt.body, frame)
                    except _Break:
                        break
                    except _Continue:
                        continue
            elif kind is ast.Return:
                value = None if stmt.value is None else (
                    (yield from self._eval_g(stmt.value, frame)) if self._blocks(stmt.value)
                    else self._eval(stmt.value, frame))
                raise _Return(value)
            elif kind is ast.Simple:
                yield from self._simple(stmt, frame)
            elif kind is ast.FuncDef:
                continue  # defined at compile time
            else:
                raise ScriptRuntimeError(f"cannot execute {kind.__name__}", stmt.line)

    def _simple(self, stmt: ast.Simple, frame: _Frame) -> Generator[None, None, None]:
        if stmt.kind == "halt":
            raise _Halt()
        if stmt.kind == "break":
            raise _Break()
        if stmt.kind == "continue":
            raise _Continue()
        handle = self._read(stmt.name, frame, stmt.line)
        if stmt.kind == "kill":
            self._kill(handle)
        elif stmt.kind == "join":
            while any(t.tid == handle and t.alive for t in self.threads):
                yield

    def _assign(self, stmt: ast.Assign, value: Any, frame: _Frame) -> None:
        name = stmt.name
        if stmt.index is not None:
            target = self._read(name, frame, stmt.line)
            idx = self._index_of(self._eval(stmt.index, frame), target, stmt.line)
            target[idx] = value
            return
        scope = frame.locals
        if scope is None or stmt.scope == "global":
            self.globals[name] = value
        elif stmt.scope == "local" or name in frame.declared or name in scope or name not in self.globals:
            scope[name] = value
        else:
            self.globals[name] = value

    def _read(self, name: str, frame: _Frame, line: int) -> Any:
        if frame.locals is not None and name in frame.locals:
            return frame.locals[name]
        try:
            return self.globals[name]
        except KeyError:
            raise ScriptRuntimeError(f"variable '{name}' is not initialized", line) from None

    @staticmethod
    def _truth(value: Any, line: int) -> bool:
        if isinstance(value, bool):
            return value
        if isinstance(value, int | float):
            return value != 0
        raise ScriptRuntimeError(f"expected a boolean condition, got {type(value).__name__}", line)

    @staticmethod
    def _index_of(idx: Any, target: Any, line: int) -> int:
        if not isinstance(target, list):
            raise ScriptRuntimeError(f"cannot index a {type(target).__name__}", line)
        if isinstance(idx, float) and idx.is_integer():
            idx = int(idx)
        if not isinstance(idx, int) or isinstance(idx, bool) or not 0 <= idx < len(target):
            raise ScriptRuntimeError(f"index {idx!r} out of bounds for a list of {len(target)}", line)
        return idx

    # ------------------------------------------------------------------ expressions
    def _eval(self, e: Any, frame: _Frame) -> Any:
        """Evaluate an expression that cannot consume time."""
        kind = type(e)
        if kind is ast.Num or kind is ast.Str or kind is ast.Bool:
            return e.value
        if kind is ast.Var:
            return self._read(e.name, frame, e.line)
        if kind is ast.BinOp:
            if e.op == "and":
                left = self._truth(self._eval(e.left, frame), e.line)
                return left and self._truth(self._eval(e.right, frame), e.line)
            if e.op == "or":
                return self._truth(self._eval(e.left, frame), e.line) or self._truth(self._eval(e.right, frame), e.line)
            return _binop(e.op, self._eval(e.left, frame), self._eval(e.right, frame), e.line)
        if kind is ast.Index:
            target = self._eval(e.target, frame)
            return target[self._index_of(self._eval(e.index, frame), target, e.line)]
        if kind is ast.ListLit:
            items = [self._eval(i, frame) for i in e.items]
            return self._make_list(e, items)
        if kind is ast.Unary:
            return _unary(e.op, self._eval(e.operand, frame), e.line)
        if kind is ast.Call:
            b = self.builtins[e.name]
            return b.fn(*self._bind(e, b, [self._eval(a, frame) for a in e.args],
                                    {k: self._eval(v, frame) for k, v in e.kwargs.items()}))
        if kind is ast.RunThread:
            return self._run_thread(e.name)
        raise ScriptRuntimeError(f"cannot evaluate {kind.__name__}", getattr(e, "line", 0))

    def _eval_g(self, e: Any, frame: _Frame) -> Generator[None, None, Any]:
        """Evaluate an expression that may consume time (calls a blocking function)."""
        kind = type(e)
        if kind is ast.Call:
            args = []
            for a in e.args:
                args.append((yield from self._eval_g(a, frame)) if self._blocks(a) else self._eval(a, frame))
            kwargs = {}
            for k, v in e.kwargs.items():
                kwargs[k] = (yield from self._eval_g(v, frame)) if self._blocks(v) else self._eval(v, frame)
            func = self.program.functions.get(e.name)
            if func is not None:
                return (yield from self._call_user(func, args, kwargs, frame, e.line))
            b = self.builtins[e.name]
            bound = self._bind(e, b, args, kwargs)
            if b.blocking:
                return (yield from b.fn(*bound))
            return b.fn(*bound)
        if kind is ast.BinOp and e.op in ("and", "or"):
            left = self._truth((yield from self._eval_g(e.left, frame)), e.line)
            if (e.op == "and") != left:
                return left
            return self._truth((yield from self._eval_g(e.right, frame)), e.line)
        if kind is ast.BinOp:
            left = yield from self._eval_g(e.left, frame)
            return _binop(e.op, left, (yield from self._eval_g(e.right, frame)), e.line)
        if kind is ast.Unary:
            return _unary(e.op, (yield from self._eval_g(e.operand, frame)), e.line)
        if kind is ast.Index:
            target = yield from self._eval_g(e.target, frame)
            idx = yield from self._eval_g(e.index, frame)
            return target[self._index_of(idx, target, e.line)]
        if kind is ast.ListLit:
            items = []
            for i in e.items:
                items.append((yield from self._eval_g(i, frame)))
            return self._make_list(e, items)
        return self._eval(e, frame)

    def _call_user(self, func: ast.FuncDef, args: list[Any], kwargs: dict[str, Any], frame: _Frame,
                   line: int) -> Generator[None, None, Any]:
        scope: dict[str, Any] = {}
        for i, (name, default) in enumerate(func.params):
            if i < len(args):
                scope[name] = args[i]
            elif name in kwargs:
                scope[name] = kwargs[name]
            elif default is not None:
                scope[name] = self._eval(default, frame)
            else:
                raise ScriptRuntimeError(f"{func.name}(): missing argument '{name}'", line)
        declared = func.locals_declared | {n for n, _ in func.params}
        return (yield from self._exec_body(func.body, _Frame(scope, declared)))

    def _run_thread(self, name: str) -> int:
        func = self.program.functions[name]
        gen = self._exec_body(func.body, _Frame({}, func.locals_declared))
        th = _Thread(self._new_tid(), name, gen)
        self.threads.append(th)
        return th.tid

    @staticmethod
    def _make_list(e: ast.ListLit, items: list[Any]) -> list[Any]:
        if e.pose:
            if len(items) != 6 or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in items):
                raise ScriptRuntimeError("a pose p[...] needs 6 numbers", e.line)
            return Pose(float(v) for v in items)
        return items

    @staticmethod
    def _bind(call: ast.Call, b: Builtin, args: list[Any], kwargs: dict[str, Any]) -> list[Any]:
        out = []
        for i, (name, default) in enumerate(b.params):
            if i < len(args):
                out.append(args[i])
            elif name in kwargs:
                out.append(kwargs[name])
            elif default is REQUIRED:
                raise ScriptRuntimeError(f"{call.name}(): missing argument '{name}'", call.line)
            else:
                out.append(default)
        return out


def _num(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _binop(op: str, a: Any, b: Any, line: int) -> Any:
    if op in ("==", "!="):
        eq = a == b
        return eq if op == "==" else not eq
    if op in ("<", ">", "<=", ">="):
        if not (_num(a) and _num(b)):
            raise ScriptRuntimeError(f"cannot compare {type(a).__name__} and {type(b).__name__}", line)
        return {"<": a < b, ">": a > b, "<=": a <= b, ">=": a >= b}[op]
    if isinstance(a, list) or isinstance(b, list):
        if isinstance(a, list) and isinstance(b, list):
            if len(a) != len(b):
                raise ScriptRuntimeError(f"lists of different lengths ({len(a)}, {len(b)}) in '{op}'", line)
            return [_binop(op, x, y, line) for x, y in zip(a, b, strict=True)]
        if op in ("*", "/") and isinstance(a, list):
            return [_binop(op, x, b, line) for x in a]
        if op == "*":
            return [_binop(op, a, y, line) for y in b]
        raise ScriptRuntimeError(f"'{op}' between a list and a number", line)
    if not (_num(a) and _num(b)):
        raise ScriptRuntimeError(f"'{op}' needs numbers, got {type(a).__name__} and {type(b).__name__}", line)
    if op == "+":
        return a + b
    if op == "-":
        return a - b
    if op == "*":
        return a * b
    if b == 0:
        raise ScriptRuntimeError("division by zero", line)
    return a / b if op == "/" else a % b


def _unary(op: str, v: Any, line: int) -> Any:
    if op == "not":
        return not Interpreter._truth(v, line)
    if isinstance(v, list):
        return [_unary(op, x, line) for x in v]
    if not _num(v):
        raise ScriptRuntimeError(f"unary '{op}' needs a number", line)
    return -v if op == "-" else v
