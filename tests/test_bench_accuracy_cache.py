"""The accuracy bench's reference cache (addon/cli/_bench_accuracy.py) is keyed by the source of
the modules that compute the exact model's references, so an edit of the reference cannot be
read back from images an older version drew."""

import ast
import os

from addon.cli import _bench_accuracy as acc

CORE = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "addon", "core")


def _core_imports(module):
    """The addon.core modules a core module imports (relative imports, any depth)."""
    path = os.path.join(CORE, *module.split("/")) + ".py"
    package = os.path.dirname(module)
    found = set()
    for node in ast.walk(ast.parse(open(path).read())):
        if isinstance(node, ast.ImportFrom) and node.level:
            base = (
                package.split("/")[: len(package.split("/")) - (node.level - 1)] if package else []
            )
            base = [b for b in base if b]
            mod = base + (node.module.split(".") if node.module else [])
            found.add("/".join(mod))  # from .x import y: module x, or package x's module y
            found.update("/".join(mod + [a.name]) for a in node.names)
    return {m for m in found if os.path.isfile(os.path.join(CORE, *m.split("/")) + ".py")}


def test_the_key_covers_every_module_the_reference_imports():
    """Every core module that probe_reference imports, directly or through another one, is in
    REFERENCE_MODULES (light_shading only serves probe_reference.disc_light_case, a test case
    that does not draw the cached images, so it may be left out)."""
    listed = set(acc.REFERENCE_MODULES)
    todo, seen = ["probe_reference"], set()
    while todo:
        m = todo.pop()
        if m in seen:
            continue
        seen.add(m)
        todo.extend(_core_imports(m) - seen)
    missing = seen - listed - {"light_shading"}
    assert not missing, missing


def test_the_key_follows_the_reference_source(tmp_path, monkeypatch):
    a = acc.reference_code_hash()
    assert a == acc.reference_code_hash() and len(a) == 16
    monkeypatch.setattr(acc, "REFERENCE_MODULES", acc.REFERENCE_MODULES[:-1])
    assert acc.reference_code_hash() != a
