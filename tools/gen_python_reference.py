"""Write docs/reference/python.md, the Python API reference, from the package itself.

Why generated: the reference must say what `import irl` gives, not what someone remembered to
type. Signatures come from the runtime objects (`inspect.signature`; for the Rust extension,
the types of its stubs `python/irl/_irl.pyi` with the defaults of its `__text_signature__`),
descriptions from the docstrings (the extension's are its Rust doc comments) and from the
`#:` comment above a constant. python/tests/test_reference.py fails when the committed page
differs from what this script writes, and checks that the stubs match the extension.

Run it with the package's venv, after installing the package from this checkout:

    target/py-venv/bin/python tools/gen_python_reference.py          # rewrite the page
    target/py-venv/bin/python tools/gen_python_reference.py --check  # exit 1 if it is stale

The installed package must be this checkout's (`pip install --no-build-isolation .`): the
script refuses to run when an installed Python file differs from python/irl/.
"""

from __future__ import annotations

import argparse
import ast
import inspect
import os
import sys
import tempfile
from pathlib import Path
from typing import Any, Optional

ROOT = Path(__file__).resolve().parent.parent
PAGE = ROOT / "docs" / "reference" / "python.md"
STUB = ROOT / "python" / "irl" / "_irl.pyi"
REGENERATE = "target/py-venv/bin/python tools/gen_python_reference.py"

# The page's sections, in order: (title, anchor, module, names, intro). A module named in
# its parent's `__all__` (irl.gym, irl.worlds) is documented by its section: its docstring is
# the section's introduction. Every public name must be in exactly one section.
GROUPS = [
    (
        "Tabular problems",
        "tabular",
        "irl",
        ["Mdp", "Trajectories", "plan", "sample_demos", "learn", "LearnResult", "evaluate_reward", "TABULAR_ALGOS"],
        "An MDP in memory or from a file, demonstrations, soft planning, the tabular learners and "
        "the scores of a reward.",
    ),
    (
        "Simulators and reinforcement learning",
        "rl",
        "irl",
        ["ENV_IDS", "train", "Policy", "rollout", "evaluate_policy"],
        "Reinforcement learning on the built-in simulators (or a user's Gymnasium vector "
        "environment), and the policies it makes.",
    ),
    (
        "Imitation",
        "imitation",
        "irl",
        ["imitate", "LearnedReward"],
        "Adversarial imitation (GAIL, AIRL), behaviour cloning and DAgger on a simulator.",
    ),
    (
        "Threads",
        "threads",
        "irl",
        ["set_num_threads", "get_num_threads"],
        "How many threads irl's parallel work uses in this process; results are the same bytes "
        "whatever the count.",
    ),
    ("Gymnasium environments", "gym", "irl.gym", None, None),
    ("Benchmark worlds", "worlds", "irl.worlds", None, None),
]

# Names that cannot carry a docstring of their own and have no `#:` comment where they are
# defined (the extension's module attributes).
DESCRIBED_HERE = {
    "irl.__version__": "The package's version: that of the crates it was built from.",
}


class DocError(Exception):
    """The package or its stubs cannot be documented as they are; the message says why."""


# ----------------------------------------------------------------------------------------
# Reading the package


def installed_package():
    """Import `irl` and check that its Python files are this checkout's (the page reads their
    docstrings and signatures at run time; the stubs it reads from python/irl/ directly)."""
    try:
        import irl
        import irl.gym  # noqa: F401  (imports Gymnasium)
        import irl.worlds  # noqa: F401
    except ImportError as e:
        raise DocError(f"cannot import the package `irl` ({e}): install it (`pip install --no-build-isolation .`)") from e
    installed = Path(irl.__file__).resolve().parent
    source = ROOT / "python" / "irl"
    if installed != source.resolve():
        for f in sorted(source.iterdir()):
            if f.suffix != ".py":
                continue
            other = installed / f.name
            if not other.exists() or other.read_bytes() != f.read_bytes():
                raise DocError(
                    f"the installed package ({installed}) differs from python/irl/{f.name}: "
                    "reinstall it (`pip install --no-build-isolation .`) before generating the reference"
                )
    return irl


def module(name: str):
    return sys.modules[name]


def public_names(mod) -> list[str]:
    """`__all__`, or the names not starting with `_` (the extension's)."""
    names = getattr(mod, "__all__", None)
    if names is not None:
        return list(names)
    return sorted(n for n in dir(mod) if not n.startswith("_"))


def parse_stub() -> ast.Module:
    try:
        return ast.parse(STUB.read_text(encoding="utf-8"), filename=str(STUB))
    except (OSError, SyntaxError) as e:
        raise DocError(f"{STUB.relative_to(ROOT)}: {e}") from e


def stub_classes(stub: ast.Module) -> dict[str, ast.ClassDef]:
    return {n.name: n for n in stub.body if isinstance(n, ast.ClassDef)}


def stub_members(cls: ast.ClassDef) -> list[ast.stmt]:
    """The members a class stub declares: methods, properties and annotated attributes."""
    return [n for n in cls.body if isinstance(n, (ast.FunctionDef, ast.AnnAssign))]


def member_name(node: ast.stmt) -> str:
    return node.name if isinstance(node, ast.FunctionDef) else node.target.id


def decorators(fn: ast.FunctionDef) -> set[str]:
    return {ast.unparse(d) for d in fn.decorator_list}


def doc_comment(mod, name: str) -> Optional[str]:
    """The `#:` comment lines just above `name = ...` in the module's source."""
    try:
        lines = inspect.getsource(mod).splitlines()
    except (OSError, TypeError):
        return None
    for i, line in enumerate(lines):
        if line.startswith(f"{name} =") or line.startswith(f"{name}:"):
            block = []
            j = i - 1
            while j >= 0 and lines[j].startswith("#:"):
                block.insert(0, lines[j][2:].strip())
                j -= 1
            return " ".join(block) or None
    return None


def literal_value(mod, name: str) -> Optional[str]:
    """The source of `name = <literal>` when the value is a literal, else None (a value
    computed at import, such as the simulators the extension was built with, is not shown)."""
    try:
        tree = ast.parse(inspect.getsource(mod))
    except (OSError, TypeError, SyntaxError):
        return None
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(isinstance(t, ast.Name) and t.id == name for t in node.targets):
            try:
                ast.literal_eval(node.value)
            except ValueError:
                return None
            return ast.unparse(node.value)
    return None


# ----------------------------------------------------------------------------------------
# Signatures


def annotation_text(a: Any) -> str:
    """An annotation as written (with `from __future__ import annotations` it is the source)."""
    if isinstance(a, str):
        return a
    return inspect.formatannotation(a)


def runtime_parameters(obj) -> Optional[list[inspect.Parameter]]:
    try:
        return list(inspect.signature(obj).parameters.values())
    except (TypeError, ValueError):
        return None


def format_parameters(params: list[tuple[str, inspect._ParameterKind, Optional[str], Optional[str]]]) -> list[str]:
    """(name, kind, annotation, default) as Python writes them, with `/` and `*` markers."""
    out = []
    saw_kw_marker = False
    for i, (name, kind, ann, default) in enumerate(params):
        if kind == inspect.Parameter.KEYWORD_ONLY and not saw_kw_marker:
            out.append("*")
            saw_kw_marker = True
        text = name
        if kind == inspect.Parameter.VAR_POSITIONAL:
            text = "*" + name
            saw_kw_marker = True
        elif kind == inspect.Parameter.VAR_KEYWORD:
            text = "**" + name
        if ann is not None:
            text += f": {ann}"
        if default is not None:
            text += f" = {default}" if ann is not None else f"={default}"
        out.append(text)
        last_posonly = kind == inspect.Parameter.POSITIONAL_ONLY and (i + 1 == len(params) or params[i + 1][1] != kind)
        if last_posonly:
            out.append("/")
    return out


def python_signature(obj) -> tuple[list[str], Optional[str]]:
    """A Python function's parameters and return annotation, as its source writes them."""
    sig = inspect.signature(obj)
    params = []
    for p in sig.parameters.values():
        ann = None if p.annotation is inspect.Parameter.empty else annotation_text(p.annotation)
        default = None if p.default is inspect.Parameter.empty else repr(p.default)
        params.append((p.name, p.kind, ann, default))
    ret = None if sig.return_annotation is inspect.Signature.empty else annotation_text(sig.return_annotation)
    return format_parameters(params), ret


def annotation_source(node: Optional[ast.expr]) -> Optional[str]:
    """A stub's annotation as written; a quoted forward reference (`"Mdp"`) without quotes."""
    if node is None:
        return None
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return node.value
    return ast.unparse(node)


def stub_signature(fn: ast.FunctionDef, runtime, skip_self: bool) -> tuple[list[str], Optional[str]]:
    """A stub's parameters with its types and, where the stub writes `...`, the extension's
    default (from `__text_signature__`)."""
    P = inspect.Parameter
    args = fn.args
    rt = {p.name: p for p in (runtime_parameters(runtime) or [])}

    def param(a: ast.arg, kind, default: Optional[ast.expr]):
        return (a.arg, kind, annotation_source(a.annotation), default_text(default, rt.get(a.arg)))

    positional = args.posonlyargs + args.args
    defaults = [None] * (len(positional) - len(args.defaults)) + list(args.defaults)
    params = []
    for i, (a, d) in enumerate(zip(positional, defaults)):
        if not (skip_self and i == 0):
            params.append(param(a, P.POSITIONAL_ONLY if a in args.posonlyargs else P.POSITIONAL_OR_KEYWORD, d))
    if args.vararg:
        params.append(param(args.vararg, P.VAR_POSITIONAL, None))
    params += [param(a, P.KEYWORD_ONLY, d) for a, d in zip(args.kwonlyargs, args.kw_defaults)]
    if args.kwarg:
        params.append(param(args.kwarg, P.VAR_KEYWORD, None))
    return format_parameters(params), annotation_source(fn.returns)


def default_text(node: Optional[ast.expr], runtime: Optional[inspect.Parameter]) -> Optional[str]:
    if node is None:
        return None
    elided = isinstance(node, ast.Constant) and node.value is Ellipsis
    if elided and runtime is not None and runtime.default is not inspect.Parameter.empty:
        return repr(runtime.default)
    return ast.unparse(node)


def signature_block(prefix: str, params: list[str], ret: Optional[str]) -> str:
    """`prefix(params) -> ret`, on one line when it fits in 88 columns, else one parameter a
    line (black's layout)."""
    tail = f" -> {ret}" if ret else ""
    one = f"{prefix}({', '.join(params)}){tail}"
    if len(one) <= 88 or not params:
        body = one
    else:
        body = f"{prefix}(\n" + "".join(f"    {p},\n" for p in params) + f"){tail}"
    return f"```pyi\n{body}\n```\n"


# ----------------------------------------------------------------------------------------
# Markdown


def escape(text: str) -> str:
    """Markdown-escape a docstring line outside its code spans (docstrings quote code in
    backticks, which stays code)."""
    out = []
    for i, part in enumerate(text.split("`")):
        if i % 2 == 1:
            out.append(part)
            continue
        s = ""
        for c in part:
            if c in "\\*_[]{}|#>":
                s += "\\" + c
            elif c == "<":
                s += "&lt;"
            else:
                s += c
        out.append(s)
    return "`".join(out)


def markdown_doc(doc: Optional[str]) -> str:
    """A docstring as Markdown: paragraphs escaped, indented blocks kept as code blocks."""
    if not doc:
        return ""
    lines = inspect.cleandoc(doc).splitlines()
    out = []
    for line in lines:
        if line.startswith("    ") or not line.strip():
            out.append(line.rstrip())
        else:
            out.append(escape(line.rstrip()))
    return "\n".join(out).strip() + "\n"


def table_cell(text: Optional[str]) -> str:
    if not text:
        return ""
    return escape(" ".join(inspect.cleandoc(text).split()))


def anchor_id(qual: str) -> str:
    """The anchor of a documented name: its dotted path, dunders without their underscores
    (`irl.version`), which Markdown would read as emphasis."""
    return qual.replace("__", "")


def heading(level: int, title: str, qual: str) -> str:
    return f"{'#' * level} `{title}` {{ #{anchor_id(qual)} }}\n"


# ----------------------------------------------------------------------------------------
# Entries


def runtime_doc(obj) -> Optional[str]:
    doc = getattr(obj, "__doc__", None)
    return doc if doc and doc.strip() else None


def extension_class(name: str, cls, stub: ast.ClassDef, qual: str) -> str:
    """A class of the extension: constructor, methods (with their docstrings), attributes."""
    out = [heading(3, qual, qual)]
    init = next((n for n in stub.body if isinstance(n, ast.FunctionDef) and n.name == "__init__"), None)
    if init is not None:
        params, _ = stub_signature(init, cls, skip_self=True)
        out.append(signature_block(name, params, None))
    doc = runtime_doc(cls) or ast.get_docstring(stub)
    out.append(markdown_doc(doc))
    if init is None:
        load = isinstance(inspect.getattr_static(cls, "load", None), staticmethod)
        made = f"[`{name}.load`](#{anchor_id(qual)}.load) reads one from its file and the" if load else "the"
        out.append(f"No constructor: {made} functions on this page return one.\n")
    attributes = []
    for node in stub_members(stub):
        mname = member_name(node)
        if mname.startswith("__") and mname != "__len__":
            continue
        static = inspect.getattr_static(cls, mname, None)
        if isinstance(node, ast.AnnAssign) or "property" in decorators(node):
            typ = annotation_source(node.annotation if isinstance(node, ast.AnnAssign) else node.returns)
            # (An attribute the Python layer sets on the instance has no descriptor: no doc.)
            attributes.append((mname, typ, runtime_doc(static) if static is not None else None))
            continue
        member = getattr(cls, mname)
        is_static = "staticmethod" in decorators(node)
        params, ret = stub_signature(node, member, skip_self=False)
        shown = f"len({name[0].lower()}{name[1:]})" if mname == "__len__" else None
        out.append(heading(4, f"{name}.{mname}", f"{qual}.{mname}"))
        if shown:
            out.append(f"```pyi\n{shown} -> {ret}\n```\n")
        else:
            out.append(signature_block(("@staticmethod\ndef " if is_static else "def ") + mname, params, ret))
        text = runtime_doc(member) if mname != "__len__" else None
        out.append(markdown_doc(text or ast.get_docstring(node)))
    if attributes:
        rows = "".join(f"| `{m}` | `{t}` | {table_cell(d)} |\n" for m, t, d in attributes)
        out.append(f"**Attributes of `{name}`**\n\n| name | type | |\n|---|---|---|\n{rows}")
    return "\n".join(o for o in out if o)


def python_class(name: str, cls, qual: str) -> str:
    """A class written in Python (irl.gym's): constructor, bases, its own public members."""
    out = [heading(3, qual, qual)]
    params, _ = python_signature(cls)
    out.append(signature_block(name, params, None))
    bases = [f"`{b.__module__}.{b.__qualname__}`" for b in cls.__bases__ if b is not object]
    text = markdown_doc(inspect.getdoc(cls))
    if bases:
        text = (text + "\n" if text else "") + f"Bases: {', '.join(bases)}.\n"
    out.append(text)
    for mname, member in vars(cls).items():
        if mname.startswith("_"):
            continue
        if isinstance(member, property):
            ann = member.fget.__annotations__.get("return") if member.fget else None
            prefix = f"{name}.{mname}"
            out.append(heading(4, prefix, f"{qual}.{mname}"))
            kind = "property" + (" (settable)" if member.fset else "")
            out.append(f"```pyi\n{mname}: {annotation_text(ann) if ann else 'Any'}  # {kind}\n```\n")
            out.append(markdown_doc(member.__doc__))
        elif inspect.isfunction(member):
            params, ret = python_signature(member)
            out.append(heading(4, f"{name}.{mname}", f"{qual}.{mname}"))
            out.append(signature_block(f"def {mname}", params, ret))
            out.append(markdown_doc(inspect.getdoc(member) if member.__doc__ else None))
    return "\n".join(o for o in out if o)


def function(name: str, fn, qual: str) -> str:
    params, ret = python_signature(fn)
    parts = [heading(3, qual, qual), signature_block(f"def {name}", params, ret), markdown_doc(inspect.getdoc(fn))]
    return "\n".join(o for o in parts if o)


def constant(name: str, value, mod, qual: str, documented: dict[str, str]) -> str:
    literal = literal_value(mod, name)
    typ = type(value).__name__
    if isinstance(value, tuple) and all(isinstance(v, str) for v in value):
        typ = "tuple[str, ...]"
    line = f"{name}: {typ}" + (f" = {literal}" if literal else "")
    doc = doc_comment(mod, name) or DESCRIBED_HERE.get(qual)
    if doc is None:
        # The same object under another documented name (irl.gym.ENV_IDS is irl.ENV_IDS).
        twin = next((q for q, v in documented.items() if q.rsplit(".", 1)[1] == name and v == value), None)
        if twin is None:
            raise DocError(
                f"{qual}: no `#:` comment above its definition and no description in DESCRIBED_HERE "
                "(tools/gen_python_reference.py)"
            )
        text = f"The same as [`{twin}`](#{anchor_id(twin)}).\n"
    else:
        text = markdown_doc(doc)
    documented[qual] = value
    return "\n".join([heading(3, qual, qual), f"```pyi\n{line}\n```\n", text])


def entry(mod, name: str, stub: ast.Module, documented: dict[str, Any]) -> str:
    qual = f"{mod.__name__}.{name}"
    obj = getattr(mod, name)
    classes = stub_classes(stub)
    ext = module("irl._irl")
    if inspect.isclass(obj) and getattr(ext, name, None) is obj:
        if name not in classes:
            raise DocError(f"{qual} is the extension's class `{name}`, which {STUB.relative_to(ROOT)} does not declare")
        return extension_class(name, obj, classes[name], qual)
    if inspect.isclass(obj):
        return python_class(name, obj, qual)
    if inspect.isfunction(obj):
        return function(name, obj, qual)
    if inspect.ismodule(obj):
        raise DocError(f"{qual} is a module: give it a section of its own in GROUPS")
    return constant(name, obj, mod, qual, documented)


# ----------------------------------------------------------------------------------------
# The page


def sections() -> list[tuple[str, str, Any, list[str], Optional[str]]]:
    """GROUPS with each section's names filled in, checked: every public name of `irl` and of
    its documented submodules is in exactly one section."""
    irl = installed_package()
    out = []
    placed: dict[str, str] = {}
    for title, anchor, modname, names, intro in GROUPS:
        mod = module(modname)
        if names is None:
            names = public_names(mod)
            intro = inspect.getdoc(mod)
            placed[modname] = title
        for n in names:
            q = f"{modname}.{n}"
            if q in placed:
                raise DocError(f"{q} is in two sections of GROUPS: {placed[q]!r} and {title!r}")
            if not hasattr(mod, n):
                raise DocError(f"GROUPS names {q}, which the package does not have")
            placed[q] = title
        out.append((title, anchor, mod, names, intro))
    missing = []
    for n in public_names(irl):
        obj = getattr(irl, n)
        q = obj.__name__ if inspect.ismodule(obj) else f"irl.{n}"
        if q not in placed and n != "__version__":
            missing.append(q)
    if missing:
        raise DocError(f"public names in no section of GROUPS (tools/gen_python_reference.py): {', '.join(missing)}")
    return out


def render() -> str:
    """The page, as the package and its stubs give it."""
    irl = installed_package()
    stub = parse_stub()
    documented: dict[str, Any] = {}
    out = [
        "# Python API\n",
        "<!-- Generated by tools/gen_python_reference.py from the installed package `irl`, its\n"
        "docstrings and python/irl/_irl.pyi; do not edit: run\n"
        f"`{REGENERATE}`. -->\n",
        markdown_doc(inspect.getdoc(irl)),
        "How the arguments map to the command line's flags, and the files both read and write: "
        "[File formats and verbs](../interfaces.md#9-the-python-package-import-irl).\n",
        constant("__version__", irl.__version__, irl, "irl.__version__", documented),
    ]
    for title, anchor, mod, names, intro in sections():
        out.append(f"## {title} {{ #{anchor} }}\n")
        if intro:
            if mod.__name__ != "irl":
                out.append(f"`import {mod.__name__}`\n")
            out.append(markdown_doc(intro))
        for n in names:
            out.append(entry(mod, n, stub, documented))
    return "\n".join(o.rstrip("\n") + "\n" for o in out if o).rstrip("\n") + "\n"


def write_atomic(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name + ".", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise


def main(argv: Optional[list[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="exit 1 if the page differs from what would be written")
    args = ap.parse_args(argv)
    try:
        text = render()
    except DocError as e:
        print(f"gen_python_reference: {e}", file=sys.stderr)
        return 2
    rel = PAGE.relative_to(ROOT)
    if args.check:
        have = PAGE.read_text(encoding="utf-8") if PAGE.exists() else None
        if have != text:
            print(f"{rel} is stale: run `{REGENERATE}`", file=sys.stderr)
            return 1
        return 0
    write_atomic(PAGE, text)
    print(f"wrote {rel}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
