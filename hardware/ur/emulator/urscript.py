"""URScript compiler for the emulated controller: a lark grammar (``urscript.lark``) and a
transformer into small AST nodes the interpreter executes.

:func:`compile_program` raises :class:`ScriptCompileError` with the line and column, like a
controller's compile error: the program does not start. Besides syntax it checks that every
called function is defined or built in, and that ``kill``/``join`` name variables.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cache
from importlib.resources import files
from typing import Any

from lark import Lark, Token, Transformer, v_args
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken

from hardware.errors import HardwareError


class ScriptCompileError(HardwareError):
    """A program the controller refuses: ``line`` and ``column`` (1-based) and the reason."""

    def __init__(self, message: str, line: int = 0, column: int = 0) -> None:
        super().__init__(f"compile error: line {line}: {message}" if line else f"compile error: {message}")
        self.line, self.column, self.reason = line, column, message


# --------------------------------------------------------------------------- AST
@dataclass
class Node:
    line: int


@dataclass
class Num(Node):
    value: float | int


@dataclass
class Str(Node):
    value: str


@dataclass
class Bool(Node):
    value: bool


@dataclass
class Var(Node):
    name: str


@dataclass
class Call(Node):
    name: str
    args: list[Any]
    kwargs: dict[str, Any]


@dataclass
class RunThread(Node):
    name: str


@dataclass
class ListLit(Node):
    items: list[Any]
    pose: bool = False


@dataclass
class Index(Node):
    target: Any
    index: Any


@dataclass
class BinOp(Node):
    op: str
    left: Any
    right: Any


@dataclass
class Unary(Node):
    op: str  # "-", "+", "not"
    operand: Any


@dataclass
class Assign(Node):
    name: str
    value: Any
    scope: str = ""  # "", "global", "local"
    index: Any = None


@dataclass
class ExprStmt(Node):
    expr: Any


@dataclass
class Return(Node):
    value: Any


@dataclass
class Simple(Node):
    kind: str  # halt | break | continue
    name: str = ""  # kill/join target


@dataclass
class If(Node):
    branches: list[tuple[Any, list[Any]]]
    orelse: list[Any]


@dataclass
class While(Node):
    cond: Any
    body: list[Any]


@dataclass
class FuncDef(Node):
    name: str
    params: list[tuple[str, Any]]
    body: list[Any]
    thread: bool = False
    locals_declared: set[str] = field(default_factory=set)


@dataclass
class Program:
    """A compiled program: its name, the top-level function and every function/thread."""

    name: str
    main: FuncDef
    functions: dict[str, FuncDef]


def _line(tok: Any) -> int:
    return int(getattr(tok, "line", 0) or 0)


@v_args(inline=True)
class _ToAst(Transformer):
    def number(self, tok: Token) -> Num:
        text = str(tok)
        return Num(_line(tok), float(text) if any(c in text for c in ".eE") else int(text))

    def string(self, tok: Token) -> Str:
        return Str(_line(tok), str(tok)[1:-1])

    def true(self) -> Bool:
        return Bool(0, True)

    def false(self) -> Bool:
        return Bool(0, False)

    def var(self, tok: Token) -> Var:
        return Var(_line(tok), str(tok))

    def kwarg(self, name: Token, value: Any) -> tuple[str, Any]:
        return (str(name), value)

    def args(self, *items: Any) -> list[Any]:
        return list(items)

    def exprs(self, *items: Any) -> list[Any]:
        return list(items)

    def call(self, name: Token, args: list[Any] | None) -> Call:
        pos, kw = [], {}
        for a in args or []:
            if isinstance(a, tuple):
                kw[a[0]] = a[1]
            elif kw:
                raise ScriptCompileError("positional argument after a keyword argument", _line(name))
            else:
                pos.append(a)
        return Call(_line(name), str(name), pos, kw)

    def run_thread(self, name: Token) -> RunThread:
        return RunThread(_line(name), str(name))

    def pose(self, tok: Token, items: list[Any] | None) -> ListLit:
        return ListLit(_line(tok), items or [], pose=True)

    def list_lit(self, items: list[Any] | None) -> ListLit:
        return ListLit(getattr(items[0], "line", 0) if items else 0, items or [])

    def index(self, target: Any, idx: Any) -> Index:
        return Index(getattr(target, "line", 0), target, idx)

    def binop(self, left: Any, op: Token, right: Any) -> BinOp:
        return BinOp(_line(op), str(op), left, right)

    compare = binop

    def or_op(self, left: Any, right: Any) -> BinOp:
        return BinOp(getattr(left, "line", 0), "or", left, right)

    def and_op(self, left: Any, right: Any) -> BinOp:
        return BinOp(getattr(left, "line", 0), "and", left, right)

    def not_op(self, operand: Any) -> Unary:
        return Unary(getattr(operand, "line", 0), "not", operand)

    def unary(self, op: Token, operand: Any) -> Unary:
        return Unary(_line(op), str(op), operand)

    # statements
    def assign(self, name: Token, value: Any) -> Assign:
        return Assign(_line(name), str(name), value)

    def index_assign(self, name: Token, idx: Any, value: Any) -> Assign:
        return Assign(_line(name), str(name), value, index=idx)

    def global_assign(self, name: Token, value: Any) -> Assign:
        return Assign(_line(name), str(name), value, scope="global")

    def local_assign(self, name: Token, value: Any) -> Assign:
        return Assign(_line(name), str(name), value, scope="local")

    def expr_stmt(self, expr: Any) -> ExprStmt:
        return ExprStmt(getattr(expr, "line", 0), expr)

    def return_stmt(self, value: Any = None) -> Return:
        return Return(getattr(value, "line", 0), value)

    def halt_stmt(self) -> Simple:
        return Simple(0, "halt")

    def break_stmt(self) -> Simple:
        return Simple(0, "break")

    def continue_stmt(self) -> Simple:
        return Simple(0, "continue")

    def kill_stmt(self, name: Token) -> Simple:
        return Simple(_line(name), "kill", str(name))

    def join_stmt(self, name: Token) -> Simple:
        return Simple(_line(name), "join", str(name))

    def body(self, *stmts: Any) -> list[Any]:
        return list(stmts)

    def elif_clause(self, cond: Any, body: list[Any]) -> tuple[Any, list[Any]]:
        return (cond, body)

    def else_clause(self, body: list[Any]) -> list[Any]:
        return body

    def if_stmt(self, cond: Any, body: list[Any], *rest: Any) -> If:
        elifs = [r for r in rest if isinstance(r, tuple)]
        orelse = rest[-1] if rest and isinstance(rest[-1], list) else []
        return If(getattr(cond, "line", 0), [(cond, body), *elifs], orelse)

    def while_stmt(self, cond: Any, body: list[Any]) -> While:
        return While(getattr(cond, "line", 0), cond, body)

    def param(self, name: Token, default: Any = None) -> tuple[str, Any]:
        return (str(name), default)

    def params(self, *items: Any) -> list[tuple[str, Any]]:
        return list(items)

    def funcdef(self, name: Token, params: list[tuple[str, Any]] | None, body: list[Any]) -> FuncDef:
        return FuncDef(_line(name), str(name), params or [], body)

    def threaddef(self, name: Token, body: list[Any]) -> FuncDef:
        return FuncDef(_line(name), str(name), [], body, thread=True)

    def start(self, *items: Any) -> list[Any]:
        return list(items)


@cache
def _parser() -> Lark:
    grammar = files("hardware.ur.emulator").joinpath("urscript.lark").read_text(encoding="utf-8")
    return Lark(grammar, parser="lalr", propagate_positions=False, maybe_placeholders=True)


def _syntax_error(exc: UnexpectedInput) -> ScriptCompileError:
    if isinstance(exc, UnexpectedToken):
        found = "end of input" if exc.token.type == "$END" else repr(str(exc.token))
        expected = ", ".join(sorted(exc.expected)[:6])
        return ScriptCompileError(f"syntax error: unexpected {found} (expected {expected})", exc.line, exc.column)
    if isinstance(exc, UnexpectedCharacters):
        return ScriptCompileError(f"syntax error: unexpected character {exc.char!r}", exc.line, exc.column)
    if isinstance(exc, UnexpectedEOF):
        return ScriptCompileError("syntax error: unexpected end of the program (missing 'end'?)")
    return ScriptCompileError(f"syntax error: {exc}", getattr(exc, "line", 0), getattr(exc, "column", 0))


def compile_program(text: str, builtins: frozenset[str]) -> Program:
    """Parse and check a program. A text that is one ``def name(): ... end`` becomes that
    program; bare statements become a program called ``unnamed``. Raises ScriptCompileError."""
    if not text.endswith("\n"):
        text += "\n"
    try:
        tree = _parser().parse(text)
    except UnexpectedInput as exc:
        raise _syntax_error(exc) from None
    try:
        items = _ToAst().transform(tree)
    except Exception as exc:  # lark wraps transformer errors
        inner = getattr(exc, "orig_exc", exc)
        if isinstance(inner, ScriptCompileError):
            raise inner from None
        raise ScriptCompileError(str(inner)) from None
    if len(items) == 1 and isinstance(items[0], FuncDef) and not items[0].thread and not items[0].params:
        main = items[0]
    else:
        main = FuncDef(1, "unnamed", [], items)
    functions: dict[str, FuncDef] = {}
    _collect(main.body, functions)
    program = Program(main.name, main, functions)
    _check_calls(main.body, functions, builtins)
    return program


def _collect(body: list[Any], out: dict[str, FuncDef]) -> None:
    for stmt in body:
        if isinstance(stmt, FuncDef):
            if stmt.name in out:
                raise ScriptCompileError(f"'{stmt.name}' is defined twice", stmt.line)
            out[stmt.name] = stmt
            stmt.locals_declared = {s.name for s in _walk(stmt.body) if isinstance(s, Assign) and s.scope == "local"}
            _collect(stmt.body, out)


def _walk(node: Any) -> Any:
    """Every node below ``node`` (lists, tuples and dataclass fields), not into nested defs."""
    if isinstance(node, list | tuple):
        for item in node:
            yield from _walk(item)
    elif isinstance(node, dict):
        for item in node.values():
            yield from _walk(item)
    elif isinstance(node, Node):
        yield node
        if isinstance(node, FuncDef):
            return
        for value in vars(node).values():
            if isinstance(value, list | tuple | dict | Node):
                yield from _walk(value)


def _check_calls(body: list[Any], functions: dict[str, FuncDef], builtins: frozenset[str]) -> None:
    bodies = [body] + [f.body for f in functions.values()]
    for b in bodies:
        for node in _walk(b):
            if isinstance(node, Call) and node.name not in functions and node.name not in builtins:
                raise ScriptCompileError(f"unknown function '{node.name}'", node.line)
            if isinstance(node, Call) and node.name in functions and functions[node.name].thread:
                raise ScriptCompileError(f"'{node.name}' is a thread: start it with 'run {node.name}()'", node.line)
            if isinstance(node, RunThread) and (node.name not in functions or not functions[node.name].thread):
                raise ScriptCompileError(f"'run {node.name}()': no thread called '{node.name}'", node.line)
