"""The translatable subset of Python, as C, statement for statement (development only).

The one source of what runs in Python, numba and C: shearer_codegen/libm_source.py (the
kernel's sin and cos), shearer_core/cutting_picks.py (the pick model) and shearer_core/
integrator.py's RK4 are written in it, and `translate` prints them into the generated C.
Every expression is fully parenthesized in Python's order of evaluation, float constants
are hexadecimal literals (exact on every compiler), and anything outside the subset raises
ValueError, so nothing is mistranslated silently.

The subset: module constants (int or float literals, float("nan"), tuples of ints or
floats; C: static const, printed only where a translated function reads them); functions
whose parameters and return are annotated (float, int; None: C void; list: an array of
doubles the caller passes; rows: a 2-D array of doubles, rows of `row_width` (a C
expression) one after another, `a[r]` its row r as an array; a return `tuple[float, int, ...]`:
C void with one pointer per element after the parameters, `return a, b` writes through them, and
a call of it is a statement `x, y = f(...)` or `return f(...)`); locals annotated where first
assigned, or declared before by a bare `name: float` (`name: list = [0.0] * N` at the top of the body: an array of its own; `name: list =`
an array expression: a pointer into the caller's), for-loop variables (int) excepted;
statements =, op=, if/elif/else, while, for over range(), return, break, a call; array
expressions are a name, a row `a[r]`, a slice `a[i:j]` (C: a + i, read from i on) and
`x if c else y` of them. int() truncates, // and % only on non-negative ints, abs() only
on floats, math.ceil() of a float is an int (C: ceil, cast), max(a, b) of two floats is
Python's (b if b > a else a; its arguments are evaluated twice, so no calls of the
translation in them). A C array parameter is const where the function (or a callee it
passes it to) never writes through it.

For the doStep's API besides: `rows[N]` (rows of the constant N, not row_width), `longs` (an
array of C long: an index the function writes, `where`), `x is None` / `x is not None` of an
array parameter (C: a NULL pointer, an optional array), a callable parameter annotated with a
name of `callbacks` (C: its function pointer type and a `void *<name>_env` beside it, passed
first to every call: Python's closure), 2-D tables (tuples of tuples), array sizes that are
constant expressions, and `exports`: functions printed under a C name of their own, not
static, with the C types the API declares for their int scalars and return.
"""
from __future__ import annotations

import ast

_C_TYPES = {"float": "double", "int": "long long", "None": "void"}
_ARRAY_KINDS = ("list", "rows", "longs")
_BINARY = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.FloorDiv: "/", ast.Mod: "%",
           ast.BitAnd: "&", ast.BitOr: "|", ast.BitXor: "^", ast.LShift: "<<", ast.RShift: ">>"}
_INT_ONLY = (ast.FloorDiv, ast.Mod, ast.BitAnd, ast.BitOr, ast.BitXor, ast.LShift, ast.RShift)
_COMPARE = {ast.Eq: "==", ast.NotEq: "!=", ast.Lt: "<", ast.LtE: "<=", ast.Gt: ">", ast.GtE: ">="}
# Ordered comparisons of doubles (or of a double and an int, converted: exact below 2^53) as C's
# quiet macros: false on a NaN as in Python, and no FE_INVALID raised (C's < signals on a NaN;
# == and != are quiet already).
_QUIET = {ast.Lt: "isless", ast.LtE: "islessequal", ast.Gt: "isgreater", ast.GtE: "isgreaterequal"}


def hex_literal(value: float) -> str:
    if value != value:
        return "NAN"
    return value.hex()


def _constant_kind(node):
    """('int', value) / ('float', value) for a module constant's value, or raise."""
    if isinstance(node, ast.Constant) and type(node.value) in (int, float):
        return ("int" if type(node.value) is int else "float"), node.value
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
        kind, value = _constant_kind(node.operand)
        return kind, -value
    if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "float"
            and len(node.args) == 1 and isinstance(node.args[0], ast.Constant) and node.args[0].value == "nan"):
        return ("float", float("nan"))
    raise ValueError(f"no C for the constant {ast.unparse(node)!r}")


def _bare(condition: str) -> str:
    """condition without the parentheses that wrap it whole: `if ((a == b))` is clang's
    -Wparentheses-equality."""
    if not condition.startswith("("):
        return condition
    depth = 0
    for i, char in enumerate(condition):
        depth += {"(": 1, ")": -1}.get(char, 0)
        if depth == 0:
            return condition[1:-1] if i == len(condition) - 1 else condition
    return condition


def _is_math(node, name) -> bool:
    return (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == name
            and isinstance(node.func.value, ast.Name) and node.func.value.id == "math" and len(node.args) == 1
            and not node.keywords)


def _is_isfinite(node) -> bool:
    return (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "isfinite"
            and isinstance(node.func.value, ast.Name) and node.func.value.id == "math" and len(node.args) == 1
            and not node.keywords)


def _annotation(node, allowed=_C_TYPES):
    name = ast.unparse(node) if node is not None else None
    if name not in allowed:
        raise ValueError(f"annotate as {', '.join(allowed)}, not {name!r}")
    return name


def _tuple_elements(node):
    """The element kinds of a `tuple[float, int, ...]` return annotation, or None for another."""
    if isinstance(node, ast.Subscript) and isinstance(node.value, ast.Name) and node.value.id == "tuple":
        elements = node.slice.elts if isinstance(node.slice, ast.Tuple) else [node.slice]
        return tuple(_annotation(e, ("float", "int")) for e in elements)
    return None


class Signature:
    """What a caller needs of a function: its C return type and, per parameter, None (a scalar),
    True (an array it only reads: const) or False (an array it writes); outputs: the C types of a
    tuple return's elements (passed as pointers after the parameters; returns is then void)."""

    def __init__(self, returns: str, arrays: tuple, outputs: tuple = (), name: str | None = None):
        self.returns, self.arrays, self.outputs, self.name = returns, arrays, outputs, name


class Export:
    """A translated function as API: its C name (not static), and the C types of its return
    (returns) and of its int parameters (scalars: name -> "int", "long") where the API's are
    not the subset's long long."""

    def __init__(self, name: str, returns: str | None = None, scalars: dict | None = None):
        self.name, self.returns, self.scalars = name, returns, dict(scalars or {})


class _Function:
    """One function of the subset as C lines."""

    def __init__(self, node: ast.FunctionDef, constants: dict, functions: dict, row_width: str | None,
                 numbers: dict | None = None, callbacks: dict | None = None, export: Export | None = None):
        self.node, self.constants, self.functions, self.row_width = node, constants, functions, row_width
        self.numbers, self.export = dict(numbers or {}), export
        self.callbacks, self.row_widths, kinds = {}, {}, {}
        for arg in node.args.args:
            written = ast.unparse(arg.annotation) if arg.annotation is not None else None
            if callbacks and written in callbacks:
                self.callbacks[arg.arg] = callbacks[written]
                continue
            if (isinstance(arg.annotation, ast.Subscript) and isinstance(arg.annotation.value, ast.Name)
                    and arg.annotation.value.id == "rows"):
                self.row_widths[arg.arg] = self._constant_c(arg.annotation.slice)
                kinds[arg.arg] = "rows"
                continue
            kinds[arg.arg] = _annotation(arg.annotation, (*_C_TYPES, *_ARRAY_KINDS))
        self.rows = {name for name, kind in kinds.items() if kind == "rows"}
        for name in self.rows - set(self.row_widths):
            if row_width is None:
                raise ValueError(f"{node.name}: a rows parameter needs the translation's row_width")
            self.row_widths[name] = row_width
        self.longs = {name for name, kind in kinds.items() if kind == "longs"}
        # arrays: name -> (element kind, size: None for a parameter or a pointer into one)
        self.arrays = {name: ("int" if kind == "longs" else "float", None)
                       for name, kind in kinds.items() if kind in _ARRAY_KINDS}
        self.types = {name: kind for name, kind in kinds.items() if kind not in _ARRAY_KINDS}
        self.aliases = {}    # pointer locals -> the array names they may point into
        self.outputs = _tuple_elements(node.returns) or ()   # a tuple return's element kinds
        self.results = [f"result_{i}" for i in range(len(self.outputs))]   # its C pointer parameters
        self._declare(node.body, top=True)
        for loop in ast.walk(node):   # a for loop's variable is an int, unless declared otherwise
            if isinstance(loop, ast.For) and isinstance(loop.target, ast.Name):
                self.types.setdefault(loop.target.id, "int")
        self.written = self._written()
        self.read_constants = {n.id for n in self._read_nodes() if isinstance(n, ast.Name) and n.id in constants}

    def _read_nodes(self):
        """The nodes C reads: not the annotations, nor a local array's size (printed as literals)."""
        for statement in ast.walk(ast.Module(self.node.body, [])):
            if isinstance(statement, ast.AnnAssign):   # a bare `name: type` reads nothing
                if statement.value is not None and not (statement.target.id in self.arrays
                                                        and self.arrays[statement.target.id][1] is not None):
                    yield from ast.walk(statement.value)
            elif isinstance(statement, ast.stmt):
                for field, value in ast.iter_fields(statement):
                    if field in ("body", "orelse"):
                        continue
                    for child in value if isinstance(value, list) else [value]:
                        if isinstance(child, ast.AST):
                            yield from ast.walk(child)

    def _constant_c(self, node) -> str:
        """An int constant expression (a row width, an array size) as a C literal."""
        try:
            value = eval(compile(ast.Expression(node), "<size>", "eval"), {"__builtins__": {}}, self.numbers)
        except Exception as error:
            raise ValueError(f"{ast.unparse(node)!r} is not a constant int expression ({error})") from None
        if type(value) is not int:
            raise ValueError(f"{ast.unparse(node)!r} is not an int")
        return str(value)

    def returns(self) -> str:
        if self.outputs:   # a tuple's elements go out through pointers
            return "void"
        if self.export is not None and self.export.returns:
            return self.export.returns
        return _C_TYPES[_annotation(self.node.returns)]

    def c_name(self) -> str:
        return self.export.name if self.export is not None else c_name(self.node.name)

    def signature(self) -> Signature:
        arrays = tuple((a.arg not in self.written) if a.arg in self.arrays else None for a in self.node.args.args)
        return Signature(self.returns(), arrays, tuple(_C_TYPES[kind] for kind in self.outputs), self.c_name())

    def _parameters(self) -> str:
        parts = []
        for a in self.node.args.args:
            name = a.arg
            if name in self.callbacks:
                parts += [f"{self.callbacks[name][0]} {name}", f"void *{name}_env"]
            elif name in self.arrays:
                parts.append(self._array_declaration(name))
            else:
                scalars = self.export.scalars if self.export is not None else {}
                parts.append(f"{scalars.get(name, _C_TYPES[self.types[name]])} {name}")
        parts += [f"{_C_TYPES[kind]} *{name}" for kind, name in zip(self.outputs, self.results)]
        return ", ".join(parts)

    def prototype(self) -> str:
        """The C declaration, for a header."""
        return f"{self.returns()} {self.c_name()}({self._parameters()});"

    def _declare(self, body, top):
        for statement in body:
            if isinstance(statement, ast.AnnAssign):
                name = statement.target.id
                if name in self.types or name in self.arrays:
                    raise ValueError(f"{name} is declared twice")
                if name in self.results:
                    raise ValueError(f"{name} is the C name of a tuple return's element")
                if ast.unparse(statement.annotation) == "list":
                    if self._is_array(statement.value):
                        self.arrays[name] = ("float", None)
                        self.aliases[name] = self._bases(statement.value)
                    else:
                        self.arrays[name] = self._array(statement, top)
                        if self.arrays[name][1] is None:
                            raise ValueError(f"no C array for {ast.unparse(statement)!r}")
                else:
                    self.types[name] = _annotation(statement.annotation)
            for field in ("body", "orelse"):
                self._declare(getattr(statement, field, []), top=False)

    def _array(self, statement, top):
        value = statement.value
        if not (top and isinstance(value, ast.BinOp) and isinstance(value.op, ast.Mult)
                and isinstance(value.left, ast.List) and len(value.left.elts) == 1
                and isinstance(value.left.elts[0], ast.Constant) and value.left.elts[0].value == 0):
            raise ValueError(f"an array is `name: list = [0.0] * N` at the top: {ast.unparse(statement)!r}")
        return ("int" if type(value.left.elts[0].value) is int else "float"), self._constant_c(value.right)

    # -- arrays -----------------------------------------------------------------------------------

    def _is_array(self, node) -> bool:
        """Whether node is an array expression (a name, a row, a slice, a choice of them)."""
        if isinstance(node, ast.Name):
            return node.id in self.arrays
        if isinstance(node, ast.Subscript) and isinstance(node.value, ast.Name):
            return isinstance(node.slice, ast.Slice) or node.value.id in self.rows
        if isinstance(node, ast.IfExp):
            return self._is_array(node.body) and self._is_array(node.orelse)
        return False

    def _bases(self, node) -> set:
        """The array names an array expression (or an element access) points into."""
        if isinstance(node, ast.Name):
            return {node.id} if node.id in self.arrays else set()
        if isinstance(node, ast.Subscript):
            return self._bases(node.value)
        if isinstance(node, ast.IfExp):
            return self._bases(node.body) | self._bases(node.orelse)
        return set()

    def _pointer(self, node) -> str:
        """An array expression as a C pointer."""
        if isinstance(node, ast.Name) and node.id in self.arrays:
            return node.id
        if isinstance(node, ast.IfExp):
            return f"({_bare(self._expr(node.test))} ? {self._pointer(node.body)} : {self._pointer(node.orelse)})"
        if isinstance(node, ast.Subscript) and isinstance(node.value, ast.Name) and node.value.id in self.arrays:
            name, index = node.value.id, node.slice
            if isinstance(index, ast.Slice):
                if index.step is not None or index.lower is None:
                    raise ValueError(f"a slice is a[i:j]: {ast.unparse(node)!r}")
                if self._type(index.lower) != "int":
                    raise ValueError(f"a slice starts at an int: {ast.unparse(node)!r}")
                lower = self._expr(index.lower)
                return name if lower == "0" else f"({name} + {lower})"
            if name in self.rows:
                return f"({name} + {self._expr(index)} * {self.row_widths[name]})"
        raise ValueError(f"no C array for {ast.unparse(node)!r}")

    def _written(self) -> set:
        """The arrays this function writes through: assigned into, passed where a callee writes,
        or pointed into by a pointer local that is."""
        written = set()
        for node in ast.walk(self.node):
            targets = node.targets if isinstance(node, ast.Assign) else (
                [node.target] if isinstance(node, ast.AugAssign) else [])
            for target in targets:
                if isinstance(target, ast.Subscript):
                    written |= self._bases(target)
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and (
                    node.func.id in self.functions or node.func.id in self.callbacks):
                flags = self._callee(node.func.id).arrays
                for arg, const in zip(node.args, flags):
                    if const is False:
                        written |= self._bases(arg)
        grown = True
        while grown:
            grown = False
            for alias, bases in self.aliases.items():
                if alias in written and not bases <= written:
                    written |= bases
                    grown = True
        return written

    def _callee(self, name) -> Signature:
        return self.callbacks[name][1] if name in self.callbacks else self.functions[name]

    def _array_declaration(self, name) -> str:
        return f"{'' if name in self.written else 'const '}{'long' if name in self.longs else 'double'} *{name}"

    # -- lines ------------------------------------------------------------------------------------

    def lines(self) -> list:
        node = self.node
        storage = "" if self.export is not None else "static "
        out = [f"{storage}{self.returns()} {self.c_name()}({self._parameters()})", "{"]
        parameters = {a.arg for a in node.args.args}
        locals_ = {}   # C type -> its scalar locals, declared on one line
        for name, kind in self.types.items():
            if name not in parameters:
                locals_.setdefault(_C_TYPES[kind], []).append(name)
        out += [f"    {c_type} {', '.join(names)};" for c_type, names in locals_.items()]
        own = {}   # C element type -> its arrays of their own, declared on one line
        for name, (kind, size) in self.arrays.items():
            if name in parameters:
                continue
            if size is None:
                out.append(f"    {self._array_declaration(name)};")
            else:
                own.setdefault(_C_TYPES[kind], []).append(f"{name}[{size}] = {{0}}")
        out += [f"    {c_type} {', '.join(names)};" for c_type, names in own.items()]
        body = node.body
        if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
            summary = body[0].value.value.strip().split("\n\n")[0]   # the first paragraph: the rest stays in Python
            out.insert(0, f"/* {summary} */")
            body = body[1:]
        out += self._block(body, "    ")
        return out + ["}"]

    def _block(self, body, indent):
        out = []
        for statement in body:
            out += self._statement(statement, indent)
        return out

    def _statement(self, s, indent):
        if isinstance(s, ast.AnnAssign):
            name = s.target.id
            if name in self.aliases:
                return [f"{indent}{name} = {self._pointer(s.value)};"]
            if name in self.arrays or s.value is None:
                return []
            return [f"{indent}{name} = {self._expr(s.value)};"]
        if isinstance(s, ast.Assign):
            if len(s.targets) != 1:
                raise ValueError(f"one target per assignment: {ast.unparse(s)!r}")
            if isinstance(s.targets[0], ast.Tuple):
                return [f"{indent}{self._tuple_call(s.value, s.targets[0].elts)};"]
            if isinstance(s.targets[0], ast.Name) and s.targets[0].id in self.aliases:
                return [f"{indent}{s.targets[0].id} = {self._pointer(s.value)};"]
            return [f"{indent}{self._target(s.targets[0])} = {self._expr(s.value)};"]
        if isinstance(s, ast.AugAssign):   # a op= b: a = (a op b), through the same type checks
            value = ast.BinOp(ast.Name(s.target.id, ast.Load()) if isinstance(s.target, ast.Name) else s.target,
                              s.op, s.value)
            return [f"{indent}{self._target(s.target)} = {self._expr(value)};"]
        if isinstance(s, ast.Return) and self.outputs:
            return self._tuple_return(s, indent)
        if isinstance(s, ast.Return):
            return [f"{indent}return;" if s.value is None else f"{indent}return {self._expr(s.value)};"]
        if isinstance(s, ast.Expr) and isinstance(s.value, ast.Call):
            return [f"{indent}{self._expr(s.value)};"]
        if isinstance(s, ast.If):
            out = [f"{indent}if ({_bare(self._expr(s.test))}) {{"] + self._block(s.body, indent + "    ")
            if s.orelse:
                out += [f"{indent}}} else {{"] + self._block(s.orelse, indent + "    ")
            return out + [f"{indent}}}"]
        if isinstance(s, ast.While):
            if s.orelse:
                raise ValueError("no while/else")
            test = "1" if isinstance(s.test, ast.Constant) and s.test.value is True else _bare(self._expr(s.test))
            return [f"{indent}while ({test}) {{"] + self._block(s.body, indent + "    ") + [f"{indent}}}"]
        if isinstance(s, ast.For):
            return self._for(s, indent)
        if isinstance(s, ast.Break):
            return [f"{indent}break;"]
        raise ValueError(f"no C for the statement {ast.unparse(s)!r}")

    def _tuple_return(self, s, indent):
        """`return a, b` (through the result pointers) or `return f(...)` of a tuple function."""
        if isinstance(s.value, ast.Tuple) and len(s.value.elts) == len(self.outputs):
            lines = []
            for name, kind, element in zip(self.results, self.outputs, s.value.elts):
                if self._type(element) != kind:
                    raise ValueError(f"{ast.unparse(element)!r} is not the {kind} the return's annotation says")
                lines.append(f"{indent}*{name} = {self._expr(element)};")
            return lines + [f"{indent}return;"]
        if isinstance(s.value, ast.Call):
            return [f"{indent}{self._tuple_call(s.value, None)};", f"{indent}return;"]
        raise ValueError(f"return {len(self.outputs)} values: {ast.unparse(s)!r}")

    def _tuple_call(self, call, targets):
        """A call of a tuple function into targets (names of its element types), or with targets
        None into this function's own result pointers (of the same types)."""
        name = call.func.id if isinstance(call, ast.Call) and isinstance(call.func, ast.Name) else None
        outputs = self.functions[name].outputs if name in self.functions else ()
        if not outputs:
            raise ValueError(f"unpack only the call of a tuple function: {ast.unparse(call)!r}")
        if targets is None:
            if outputs != tuple(_C_TYPES[kind] for kind in self.outputs):
                raise ValueError(f"{name}() returns other types than this function: {ast.unparse(call)!r}")
            pointers = self.results
        else:
            if len(targets) != len(outputs) or not all(isinstance(t, ast.Name) for t in targets):
                raise ValueError(f"unpack {name}() into {len(outputs)} names: {ast.unparse(call)!r}")
            for target, kind in zip(targets, outputs):
                if _C_TYPES.get(self.types.get(target.id)) != kind:
                    raise ValueError(f"{target.id} is not declared as {name}()'s {kind} (a bare `name: type` first)")
            pointers = [f"&{target.id}" for target in targets]
        return self._call(call, pointers)

    def _for(self, s, indent):
        call = s.iter
        if not (isinstance(call, ast.Call) and isinstance(call.func, ast.Name) and call.func.id == "range"
                and isinstance(s.target, ast.Name) and self.types.get(s.target.id) == "int" and not s.orelse):
            raise ValueError(f"for loops run an int over range(): {ast.unparse(s)!r}")
        args = [self._expr(a) for a in call.args]
        start, stop = ("0", args[0]) if len(args) == 1 else (args[0], args[1])
        step = 1
        if len(args) == 3:
            literal = ast.literal_eval(call.args[2])
            if type(literal) is not int or literal == 0:
                raise ValueError(f"range()'s step is a nonzero int literal: {ast.unparse(s)!r}")
            step = literal
        i = s.target.id
        header = (f"for ({i} = {start}; {i} {'<' if step > 0 else '>'} {stop}; {i} += {step})"
                  if step != 1 else f"for ({i} = {start}; {i} < {stop}; {i}++)")
        return [f"{indent}{header} {{"] + self._block(s.body, indent + "    ") + [f"{indent}}}"]

    def _target(self, node):
        if isinstance(node, ast.Name):
            if node.id not in self.types:
                raise ValueError(f"{node.id} is assigned but not declared (annotate its first assignment)")
            return node.id
        if isinstance(node, ast.Subscript) and not isinstance(node.slice, ast.Slice):
            return self._element(node)
        raise ValueError(f"no C for the target {ast.unparse(node)!r}")

    def _element(self, node) -> str:
        """a[i] of an array, or of a row a[r][i]."""
        value = node.value
        if isinstance(value, ast.Name) and value.id in self.arrays and value.id not in self.rows:
            return f"{value.id}[{self._expr(node.slice)}]"
        if isinstance(value, ast.Subscript) and self._is_array(value):
            return f"{self._pointer(value)}[{self._expr(node.slice)}]"
        raise ValueError(f"no C for {ast.unparse(node)!r}")

    def _type(self, node):
        """float or int: the type of an expression, as Python computes it."""
        if isinstance(node, ast.Constant):
            return "int" if type(node.value) is int else "float"
        if isinstance(node, ast.Name):
            if node.id in self.types:
                return self.types[node.id]
            if node.id not in self.constants or self.constants[node.id][1]:
                raise ValueError(f"unknown name {node.id!r}")
            return self.constants[node.id][0]
        if isinstance(node, ast.Subscript):
            if isinstance(node.value, ast.Subscript):
                table = node.value.value
                if isinstance(table, ast.Name) and table.id in self.constants and self.constants[table.id][1]:
                    return self.constants[table.id][0]
                return "float"     # an element of a row
            name = node.value.id
            return self.arrays[name][0] if name in self.arrays else self.constants[name][0]
        if isinstance(node, ast.BinOp):
            if isinstance(node.op, ast.Div):
                return "float"
            kinds = {self._type(node.left), self._type(node.right)}
            return "float" if "float" in kinds else "int"
        if isinstance(node, ast.UnaryOp):
            return "int" if isinstance(node.op, ast.Not) else self._type(node.operand)
        if _is_isfinite(node):
            return "int"
        if _is_math(node, "ceil"):
            return "int"
        if isinstance(node, ast.Call):
            name = node.func.id
            return {"int": "int", "float": "float", "abs": "float", "max": "float"}.get(name) or {
                "double": "float", "long long": "int", "long": "int", "int": "int"}[self._callee(name).returns]
        if isinstance(node, ast.IfExp):
            return self._type(node.body)
        return "int"     # comparisons, and/or

    def _expr(self, node):
        if isinstance(node, ast.Constant):
            value = node.value
            if type(value) is int:
                return str(value)
            if type(value) is float:
                if value * 2.0 ** 30 != int(value * 2.0 ** 30):
                    raise ValueError(f"a literal with more than 30 fraction bits, {value!r}: name it")
                return repr(value)
            raise ValueError(f"no C for the constant {value!r}")
        if isinstance(node, ast.Name):
            if node.id in self.types:
                return node.id
            if node.id in self.constants and not self.constants[node.id][1]:
                return c_name(node.id)
            raise ValueError(f"unknown name {node.id!r}")
        if isinstance(node, ast.Subscript):
            name = node.value.id if isinstance(node.value, ast.Name) else None
            if name in self.constants and self.constants[name][1]:
                return f"{c_name(name)}[{self._expr(node.slice)}]"
            inner = node.value
            if (isinstance(inner, ast.Subscript) and isinstance(inner.value, ast.Name)
                    and inner.value.id in self.constants and self.constants[inner.value.id][1]):
                return f"{c_name(inner.value.id)}[{self._expr(inner.slice)}][{self._expr(node.slice)}]"
            return self._element(node)
        if isinstance(node, ast.BinOp):
            op = type(node.op)
            if op not in _BINARY:
                raise ValueError(f"no C for {ast.unparse(node)!r}")
            kinds = (self._type(node.left), self._type(node.right))
            if op in _INT_ONLY and kinds != ("int", "int"):
                raise ValueError(f"{ast.unparse(node)!r}: //, %, bit operations on ints only")
            if op is ast.Div and "float" not in kinds:
                raise ValueError(f"{ast.unparse(node)!r}: / with a float (C divides ints otherwise; an int beside a "
                                 "float converts as in Python)")
            return f"({self._expr(node.left)} {_BINARY[op]} {self._expr(node.right)})"
        if isinstance(node, ast.UnaryOp):
            if isinstance(node.op, ast.USub):
                return f"(-{self._expr(node.operand)})"
            if isinstance(node.op, ast.Not):
                return f"(!{self._expr(node.operand)})"
            raise ValueError(f"no C for {ast.unparse(node)!r}")
        if isinstance(node, ast.Compare):
            if len(node.ops) != 1:
                raise ValueError(f"no chained comparisons: {ast.unparse(node)!r}")
            left, right, op = node.left, node.comparators[0], type(node.ops[0])
            if op in (ast.Is, ast.IsNot):
                if not (isinstance(left, ast.Name) and left.id in self.arrays and isinstance(right, ast.Constant)
                        and right.value is None):
                    raise ValueError(f"`is` only as `array is None`: {ast.unparse(node)!r}")
                return f"({left.id} {'==' if op is ast.Is else '!='} 0)"
            if op in _QUIET and "float" in (self._type(left), self._type(right)):   # an int: as a double
                return f"{_QUIET[op]}({self._expr(left)}, {self._expr(right)})"
            return f"({self._expr(left)} {_COMPARE[op]} {self._expr(right)})"
        if isinstance(node, ast.BoolOp):
            joiner = " && " if isinstance(node.op, ast.And) else " || "
            return "(" + joiner.join(self._expr(v) for v in node.values) + ")"
        if isinstance(node, ast.IfExp):
            return f"({self._expr(node.test)} ? {self._expr(node.body)} : {self._expr(node.orelse)})"
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and not node.keywords:
            return self._call(node)
        if _is_isfinite(node):
            if self._type(node.args[0]) != "float":
                raise ValueError("math.isfinite() on floats only")
            return f"isfinite({self._expr(node.args[0])})"
        if _is_math(node, "ceil"):
            if self._type(node.args[0]) != "float":
                raise ValueError("math.ceil() on floats only")
            return f"((long long)ceil({self._expr(node.args[0])}))"
        raise ValueError(f"no C for {ast.unparse(node)!r}")

    def _call(self, node, pointers=None):
        """A call as a C expression; pointers: where a tuple function writes its elements."""
        name, args = node.func.id, node.args
        if name in ("int", "float", "abs") and len(args) != 1:
            raise ValueError(f"{name}() takes one argument here")
        if name == "max":
            if len(args) != 2 or {self._type(a) for a in args} != {"float"}:
                raise ValueError("max() of two floats only")
            for arg in args:
                if any(isinstance(n, ast.Call) and isinstance(n.func, ast.Name) and n.func.id != "abs"
                       for n in ast.walk(arg)):
                    raise ValueError(f"max()'s arguments are evaluated twice: no calls in them: {ast.unparse(node)!r}")
            a, b = (self._expr(arg) for arg in args)
            return f"(isgreater({b}, {a}) ? {b} : {a})"   # Python's: the first unless the second is greater
        if name == "int":
            return f"((long long)({self._expr(args[0])}))"
        if name == "float":
            return f"((double)({self._expr(args[0])}))"
        if name == "abs":
            if self._type(args[0]) != "float":
                raise ValueError("abs() on floats only (fabs)")
            return f"fabs({self._expr(args[0])})"
        if name not in self.functions and name not in self.callbacks:
            raise ValueError(f"{name}() is not a function of the translation (defined before its callers)")
        callee = self._callee(name)
        flags = callee.arrays
        if len(flags) != len(args):
            raise ValueError(f"{name}() takes {len(flags)} arguments: {ast.unparse(node)!r}")
        if bool(callee.outputs) != (pointers is not None):
            raise ValueError(f"a tuple function's call is `x, y = {name}(...)` or a return: {ast.unparse(node)!r}")
        passed = [self._pointer(a) if flag is not None else self._expr(a) for a, flag in zip(args, flags)]
        if name in self.callbacks:
            return f"{name}({', '.join([f'{name}_env'] + passed)})"
        return f"{callee.name or c_name(name)}({', '.join(passed + list(pointers or ()))})"


def _value_node(value):
    """A computed module constant's value (an int, a float or a tuple of them) as a literal node."""
    if isinstance(value, tuple):
        return ast.Tuple([_value_node(v) for v in value], ast.Load())
    if type(value) in (int, float):
        return ast.Constant(value)
    raise ValueError(f"no C for the constant value {value!r}")


def c_name(name: str) -> str:
    """A module-level Python name in C: a leading underscore (Python's private) is dropped, C
    reserves it."""
    return name.lstrip("_")


def _constant_lines(name, value):
    """((kind, is_table), C lines) of a module constant's value node, or None if it is not a number."""
    if isinstance(value, ast.Tuple) and value.elts and all(isinstance(e, ast.Tuple) for e in value.elts):
        rows = [_constant_lines(name, e) for e in value.elts]   # a table of rows: C's [n][m]
        if None in rows or len({len(e.elts) for e in value.elts}) != 1 or len({kind for kind, _ in rows}) != 1:
            return None
        kind = rows[0][0]
        c_type = "int" if kind[0] == "int" else "double"
        items = ["{" + " ".join(text[1:-1]).replace(",", ", ").replace("  ", " ").strip().rstrip(",") + "}"
                 for _, text in rows]
        return kind, [f"static const {c_type} {c_name(name)}[{len(rows)}][{len(value.elts[0].elts)}] = "
                      f"{{{', '.join(items)}}};"]
    if isinstance(value, ast.Tuple):
        if not all(isinstance(e, (ast.Constant, ast.UnaryOp)) for e in value.elts):
            return None
        numbers = [ast.literal_eval(e) for e in value.elts]
        kinds = {type(v) for v in numbers}
        if kinds not in ({int}, {float}):
            raise ValueError(f"{name}: a table holds ints or floats")
        kind = "int" if kinds == {int} else "float"
        items = [str(v) if kind == "int" else hex_literal(v) for v in numbers]
        rows = [", ".join(items[i:i + 6]) for i in range(0, len(items), 6)]
        c_type = "int" if kind == "int" else "double"
        return (kind, True), ([f"static const {c_type} {c_name(name)}[{len(numbers)}] = {{"]
                              + [f"    {row}," for row in rows[:-1]] + [f"    {rows[-1]}", "};"])
    try:
        kind, number = _constant_kind(value)
    except ValueError:
        return None
    if kind == "int":
        return (kind, False), [f"static const long long {c_name(name)} = {number};"]
    return (kind, False), [f"static const double {c_name(name)} = {hex_literal(float(number))};  /* {float(number)!r} */"]


def translate(body, functions: dict, row_width: str | None = None, values: dict | None = None,
              printed: dict | None = None, exports: dict | None = None, callbacks: dict | None = None,
              prototypes: dict | None = None) -> list:
    """The subset's module statements as C lines. functions: the callable names -> Signature (the
    C functions printed before these; the translated ones are added, callees first); row_width:
    the C expression of a rows parameter's row length; values: the module's namespace, for the
    constants it computes or imports (PARAMETERS.index("k3")): C gets their values (and asserts,
    imports and what is not a number are left to Python). A constant no function reads is left
    out (C warns of unused static constants); one that is not a number is an unknown name to a
    function that reads it. printed: the constants earlier translations of this unit printed
    (name -> C lines; updated): one with the same C is not printed twice, another is refused.
    exports: Python name -> Export; callbacks: annotation name -> (C type, Signature: the call's
    arguments after the env); prototypes: filled with each function's C declaration."""
    constants, pending, numbers = {}, [], {}
    exports = exports or {}
    printed = {} if printed is None else printed

    def constant(name, value):
        found = _constant_lines(name, value)
        if found is None:
            return
        constants[name] = found[0]
        if found[0] == ("int", False):
            numbers[name] = ast.literal_eval(value)
        if c_name(name) not in printed:   # by C name: _N and N are one C constant
            pending.append((name, found[1]))
        elif printed[c_name(name)] != found[1]:
            raise ValueError(f"{name} is a constant of two values in one translation unit")

    for node in body:
        if isinstance(node, ast.Assign) and len(node.targets) == 1 and isinstance(node.targets[0], ast.Name):
            name, value = node.targets[0].id, node.value
            if values is not None and not isinstance(value, (ast.Constant, ast.UnaryOp)):
                try:
                    value = _value_node(values[name])
                except ValueError:
                    continue
            constant(name, value)
        elif values is not None and isinstance(node, ast.Assign):   # a, b = ...: from the namespace
            for target in ast.walk(node.targets[0]):
                if isinstance(target, ast.Name):
                    try:
                        constant(target.id, _value_node(values[target.id]))
                    except ValueError:
                        pass
        elif values is not None and isinstance(node, (ast.Import, ast.ImportFrom, ast.Assert)):
            for alias in getattr(node, "names", []) if isinstance(node, ast.ImportFrom) else []:
                name = alias.asname or alias.name
                if name not in functions:
                    try:
                        constant(name, _value_node(values[name]))
                    except ValueError:
                        pass
        elif isinstance(node, ast.FunctionDef):
            function = _Function(node, constants, functions, row_width, numbers, callbacks, exports.get(node.name))
            pending.append((function, [""] + function.lines()))
            functions[node.name] = function.signature()
            if prototypes is not None:
                prototypes[node.name] = function.prototype()
        else:
            raise ValueError(f"no C for the module statement {ast.unparse(node)!r}")
    read = set().union(*(item.read_constants for item, _ in pending if isinstance(item, _Function)))
    printed.update({c_name(item): text for item, text in pending if isinstance(item, str) and item in read})
    return [line for item, text in pending if not isinstance(item, str) or item in read for line in text]
