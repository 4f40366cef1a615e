"""The API reference page, ``docs/api.md``, generated from the docstrings of :mod:`sphval.api`
(the package ``sphval/api/``).

``python -m sphval.api_doc > docs/api.md`` rewrites the page; a test checks that the
committed page is what this module generates, and :func:`missing_docstrings` lists every
public name (function, class, public method or property) without a docstring.
"""

from __future__ import annotations

import inspect
import re
import sys

from . import api

INTRO = """# The Python API

Generated from the docstrings of the package `sphval/api/` by
`python -m sphval.api_doc > docs/api.md` (a test fails when this page and the docstrings
differ). Every name is importable from
`sphval` itself (`sphval.run`, `sphval.Results`, ...). The run directory the functions read
and write is described in [run-format.md](run-format.md); runnable examples are in
`examples/` (percent-cell scripts that Jupyter and VS Code open as notebooks).

```python
import sphval

run = sphval.run("dry-bed-1", dx=0.01, t_end=0.3, out="runs/db1")
run.timeseries[["t_s", "x_front_m"]]          # units in the column names
run.snapshots[-1].position                    # (dim, N) [m], read on first use
sphval.plot_front(run).savefig("front.png")   # against Martin & Moyce (1952)
```
"""


def _members(cls) -> list[tuple[str, object]]:
    """The public methods and properties a class defines itself, in source order."""
    out = []
    for name, value in vars(cls).items():
        if name.startswith("_") or name in getattr(cls, "__dataclass_fields__", {}):
            continue
        if isinstance(value, (property, staticmethod, classmethod)) or inspect.isfunction(value):
            out.append((name, value))
    return out


def _signature(obj, drop_self: bool = False) -> str:
    """``(a: int, *, b: str = 'x') -> Run``, annotations as written in the source; one
    parameter a line when that does not fit in 88 characters."""
    try:
        sig = inspect.signature(obj)
    except (TypeError, ValueError):
        return "(...)"
    params, star, slash = [], False, False
    for p in sig.parameters.values():
        if drop_self and p.name == "self":
            continue
        if slash and p.kind is not p.POSITIONAL_ONLY:
            params.append("/")
            slash = False
        slash = slash or p.kind is p.POSITIONAL_ONLY
        if p.kind is p.KEYWORD_ONLY and not star:
            params.append("*")
            star = True
        text = {p.VAR_POSITIONAL: "*", p.VAR_KEYWORD: "**"}.get(p.kind, "") + p.name
        star = star or p.kind is p.VAR_POSITIONAL
        if p.annotation is not p.empty:
            text += f": {p.annotation}"
        if p.default is not p.empty:
            text += f" = {p.default!r}" if p.annotation is not p.empty else f"={p.default!r}"
        params.append(text)
    ret = "" if sig.return_annotation in (sig.empty, "None", None) else f" -> {sig.return_annotation}"
    one = f"({', '.join(params)}){ret}"
    if len(one) <= 80:
        return one
    return "(\n" + "".join(f"    {p},\n" for p in params) + f"){ret}"


_ROLE = re.compile(r":(?:class|func|meth|mod|attr|data):`(~?)([^`]+)`")


def _markdown(text: str) -> str:
    """Docstring text as Markdown: Sphinx roles become code spans (``~a.b.C`` shows ``C``),
    double backquotes single ones."""
    text = _ROLE.sub(lambda m: f"`{m.group(2).rsplit('.', 1)[-1] if m.group(1) else m.group(2)}`",
                     text)
    return text.replace("``", "`")


def _doc(obj) -> str:
    return _markdown(inspect.cleandoc(obj.__doc__)) if obj.__doc__ else ""


def public_objects() -> list[tuple[str, object]]:
    """(name, object) of every name in ``sphval.api.__all__``, and ``Class.member`` for the
    public methods and properties of each class."""
    out = []
    for name in api.__all__:
        obj = getattr(api, name)
        out.append((name, obj))
        if inspect.isclass(obj):
            out += [(f"{name}.{m}", v) for m, v in _members(obj)]
    return out


def missing_docstrings() -> list[str]:
    """The public names whose docstring is missing or empty."""
    missing = []
    for name, obj in public_objects():
        target = obj.fget if isinstance(obj, property) else getattr(obj, "__func__", obj)
        if not (target.__doc__ or "").strip():
            missing.append(name)
    return missing


def render() -> str:
    """The page: the module's introduction, then each public name with its signature and
    docstring (classes with their methods and properties)."""
    parts = [INTRO, "## Overview\n", _doc(api), ""]
    for name in api.__all__:
        obj = getattr(api, name)
        if inspect.isclass(obj):
            bases = [b.__name__ for b in obj.__bases__ if b is not object]
            head = f"class {name}" + (f"({', '.join(bases)})" if issubclass(obj, Exception)
                                      else _signature(obj))
        else:
            head = f"{name}{_signature(obj)}"
        parts += [f"## `{name}`\n", f"```python\n{head}\n```\n", _doc(obj), ""]
        if inspect.isclass(obj):
            for member, value in _members(obj):
                if isinstance(value, property):
                    parts += [f"### `{name}.{member}` (property)\n", _doc(value.fget), ""]
                else:
                    fn = getattr(value, "__func__", value)
                    sig = _signature(fn, drop_self=True)
                    parts += [f"### `{name}.{member}{sig}`\n", _doc(fn), ""]
    return "\n".join(parts).rstrip() + "\n"


def main() -> int:
    """Print the page (``python -m sphval.api_doc > docs/api.md``)."""
    sys.stdout.write(render())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
