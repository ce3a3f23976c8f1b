"""Shell completion of ``heli run`` without Hydra: each TAB starts a process, so nothing is composed.

Groups and their options come from the ``conf/`` folders (``options.group_options``);
keys from the schema's dataclasses, read as source text (``ast``) so that neither
Hydra nor OmegaConf is imported: a node's keys are its class's fields, with those of
the classes it extends and of the kinds that extend it (``controller.`` offers the
fields of every controller kind).
"""

from __future__ import annotations

import ast
from importlib import resources

#: The modules that hold the schema's dataclasses (the plant's parameters give ``controller.nominal`` its keys).
SCHEMA_MODULES = (*(("heli_cli.config", m) for m in ("schema", "controller", "plant", "reference", "envelope",
                                                      "disturbance", "shapes")), ("heli_cli.model", "plant"))
#: The class of the whole config.
ROOT = "HeliConfig"


def _schema_classes() -> dict[str, tuple[list[str], list[tuple[str, str]]]]:
    """``{class name: (its base classes' names, [(field, annotation's last name), ...])}`` of the schema modules."""
    classes: dict[str, tuple[list[str], list[tuple[str, str]]]] = {}
    for package, module in SCHEMA_MODULES:
        tree = ast.parse(resources.files(package).joinpath(f"{module}.py").read_text(encoding="utf-8"))
        for node in tree.body:
            made = _made_from(node)
            if made is not None:
                classes[made[0]] = ([made[1]], [])
            if not isinstance(node, ast.ClassDef):
                continue
            fields = [(item.target.id, _type_name(item.annotation)) for item in node.body
                      if isinstance(item, ast.AnnAssign) and isinstance(item.target, ast.Name)]
            classes[node.name] = ([b.id for b in node.bases if isinstance(b, ast.Name)], fields)
    return classes


def _made_from(node) -> tuple[str, str] | None:
    """(``X``, ``Y``) of ``X = make_dataclass("X", [... for f in fields(Y)])``: X has Y's fields; else None."""
    if not (isinstance(node, ast.Assign) and isinstance(node.value, ast.Call)
            and getattr(node.value.func, "id", "") == "make_dataclass" and isinstance(node.targets[0], ast.Name)):
        return None
    for call in ast.walk(node.value):
        if isinstance(call, ast.Call) and getattr(call.func, "id", "") == "fields" and call.args \
                and isinstance(call.args[0], ast.Name):
            return node.targets[0].id, call.args[0].id
    return None


def _type_name(annotation) -> str:
    """``PlantConfig`` of ``PlantConfig``; ``""`` for any other annotation (a leaf)."""
    if isinstance(annotation, ast.Constant) and isinstance(annotation.value, str):  # a quoted annotation
        return annotation.value
    return annotation.id if isinstance(annotation, ast.Name) else ""


class SchemaKeys:
    """The keys of the config's nodes, from the schema's source (see the module docstring)."""

    def __init__(self):
        self.classes = _schema_classes()

    def _related(self, name: str) -> list[str]:
        """``name``, the classes it extends and the classes that extend it."""
        related, todo = [], [name]
        while todo:
            current = todo.pop()
            if current in related or current not in self.classes:
                continue
            related.append(current)
            todo += self.classes[current][0]
            todo += [other for other, (bases, _) in self.classes.items() if current in bases]
        return related

    def fields(self, path: str) -> dict[str, bool]:
        """``{key: whether it is a node}`` of the node at ``path`` (``""``: the whole config, ``controller.rbf``)."""
        names = [ROOT]
        for part in [p for p in path.split(".") if p]:
            names = [t for n in names for c in self._related(n) for f, t in self.classes[c][1] if f == part and t]
        out: dict[str, bool] = {}
        for name in names:
            for cls in self._related(name):
                for key, type_name in self.classes[cls][1]:
                    out[key] = out.get(key, False) or type_name in self.classes
        return out


def _current_word(words: list[str], incomplete: str) -> tuple[str, str]:
    """The word being completed with the shell's split at ``=`` undone (bash breaks ``case=1`` into ``case``,
    ``=``, ``1``), and the part of it the shell already shows."""
    if words and words[-1] == "=":
        shown = f"{words[-2] if len(words) > 1 else ''}="
        return shown + incomplete, shown
    if incomplete == "=" and words:
        return f"{words[-1]}=", f"{words[-1]}="
    return incomplete, ""


def complete_words(words: list[str], incomplete: str) -> list[str]:
    """Completions of ``incomplete`` after the arguments ``words`` of ``heli run``.

    ``case=`` -> the options ``1 2 3``; ``contr`` -> ``controller=`` (the group) and
    ``controller.`` (its keys); ``controller.c`` -> ``controller.c1=``, ... A value is
    not guessed. Hydra's groups and keys that heli takes (``config.guard``) only for a
    word that starts with ``hydra``.
    """
    from heli_cli.config.guard import HYDRA_GROUPS, HYDRA_KEYS
    from heli_cli.config.options import group_options

    word, shown = _current_word([w for w in words if w not in ("-m", "--multirun")], incomplete)
    sign = word[:len(word) - len(word.lstrip("+~"))]
    body = word[len(sign):]
    groups = {**group_options(), **{group: list(options) for group, options in HYDRA_GROUPS.items()}}
    if "=" in body:
        key, _, value = body.partition("=")
        options = groups.get(key.split("@", 1)[0], [])
        found = [f"{word[:len(word) - len(value)]}{o}" for o in options if o.startswith(value)]
    elif body.startswith("hydra"):
        found = sorted(f for f in [*(f"{g}=" for g in HYDRA_GROUPS), *(f"{k}=" for k in HYDRA_KEYS)]
                       if f.startswith(word))
    else:
        parent, dot, _ = body.rpartition(".")
        keys = SchemaKeys().fields(parent)
        prefix = f"{parent}." if dot else ""
        found = [f"{sign}{prefix}{k}{'.' if node else '='}" for k, node in keys.items()]
        if not dot:
            found += [f"{sign}{g}=" for g in groups if not g.startswith("hydra")]
        found = sorted({f for f in found if f.startswith(word)})
    return [f[len(shown):] if shown and f.startswith(shown) else f for f in found]


def shell_word(incomplete: str, environ) -> str:
    """The word being completed as bash has it: click hands ``""`` for bash's word ``=`` (after ``case=``), which
    ``complete_words`` must see as ``=`` to offer the group's options."""
    words, index = environ.get("COMP_WORDS"), environ.get("COMP_CWORD", "")
    if incomplete or words is None or not index.isdigit():
        return incomplete
    split = words.split(" ")
    return "=" if int(index) < len(split) and split[int(index)] == "=" else incomplete
