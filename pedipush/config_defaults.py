"""configs/defaults.yaml: the runtime defaults rendered from the pydantic models, with their docs.

Run ``python -m pedipush.config_defaults`` after changing a setting to regenerate the file;
``tests/unit/test_config.py`` fails while the file and the models disagree.
"""

from __future__ import annotations

import enum
import inspect
import io
import logging
import sys
import textwrap
import tokenize
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any

import yaml
from pydantic import BaseModel

from pedipush.config import CONFIG_DIR, DEFAULT_SCENE, PedipushConfig

log = logging.getLogger(__name__)

DEFAULTS_FILE = CONFIG_DIR / "defaults.yaml"
#: sections not written: the robot's constants have their own file (configs/robot/spot.yaml)
SKIPPED = ("robot",)
#: fields written as a comment only: their default is a path on this machine
MACHINE_PATHS: dict[tuple[str, ...], str] = {
    ("sim", "scene"): "configs/scenes/default.yaml",
    ("control", "learned", "policy_path"): "configs/policies/pedipulation.onnx",
}
#: comments longer than fits on a key's line go on wrapped lines above it
LINE_WIDTH = 110
HEADER = """\
# pedipush runtime defaults, generated from the pydantic models (pedipush/config.py and each
# package's settings module) by `python -m pedipush.config_defaults`; do not edit by hand.
# Copy this file, keep only the keys you change, and pass it with `--config FILE` (then
# `--set a.b=c` overrides on top). The robot's constants are configs/robot/spot.yaml.
"""


@dataclass
class FieldDocs:
    """What a model's source says about its fields: docs (``#:`` lines above, a trailing
    comment) and section headers (``# …`` lines above a field)."""

    doc: dict[str, str] = field(default_factory=dict)
    section: dict[str, str] = field(default_factory=dict)


@cache
def field_docs(model: type[BaseModel]) -> FieldDocs:
    """The comments around each field of ``model``'s class body (read from its source)."""
    out = FieldDocs()
    try:
        src = inspect.getsource(model)
    except (OSError, TypeError):
        log.debug("no source for %s: its fields go undocumented", model.__name__)
        return out
    pending_doc: list[str] = []
    pending_section: list[str] = []
    current: str | None = None  # the field whose logical line is being read
    tokens = tokenize.generate_tokens(io.StringIO(src).readline)
    line_start = True
    for tok in tokens:
        if tok.type == tokenize.COMMENT:
            text = tok.string.lstrip("#")
            if current is not None:
                out.doc[current] = (out.doc.get(current, "") + " " + text.strip()).strip()
            elif line_start and tok.start[1] == 4:
                if tok.string.startswith("#:"):
                    pending_doc.append(text[1:].strip() if text.startswith(":") else text.strip())
                else:
                    pending_section.append(text.strip())
            continue
        if tok.type in (tokenize.NL, tokenize.NEWLINE):
            if tok.type == tokenize.NEWLINE:
                current = None
            line_start = True
            continue
        if tok.type in (tokenize.INDENT, tokenize.DEDENT):
            continue
        if line_start and tok.type == tokenize.NAME and tok.start[1] == 4 and tok.string in model.model_fields:
            current = tok.string
            if pending_doc:
                out.doc[current] = " ".join(pending_doc)
            if pending_section:
                out.section[current] = " ".join(pending_section)
        pending_doc, pending_section = [], []
        line_start = False
    return out


def _scalar(value: Any) -> str:
    if isinstance(value, enum.Enum):
        value = value.value
    if isinstance(value, Path):
        value = str(value)
    if isinstance(value, tuple):
        value = [_plain(v) for v in value]
    text = yaml.safe_dump(value, default_flow_style=True, width=10_000, allow_unicode=True).strip()
    return text[: -len("...")].strip() if text.endswith("...") else text


def _plain(value: Any) -> Any:
    if isinstance(value, enum.Enum):
        return value.value
    if isinstance(value, tuple | list):
        return [_plain(v) for v in value]
    return value


def _emit(out: list[str], pad: str, line: str, doc: str) -> None:
    """``line`` with ``doc`` as its trailing comment, or as wrapped comment lines above it when
    the line would grow past LINE_WIDTH."""
    if not doc:
        out.append(f"{pad}{line}")
    elif len(pad) + len(line) + len(doc) + 4 <= LINE_WIDTH:
        out.append(f"{pad}{line}  # {doc}")
    else:
        out.extend(textwrap.wrap(doc, LINE_WIDTH, initial_indent=f"{pad}# ", subsequent_indent=f"{pad}# "))
        out.append(f"{pad}{line}")


def _render(model: type[BaseModel], values: dict[str, Any], indent: int, path: tuple[str, ...], out: list[str]) -> None:
    docs = field_docs(model)
    pad = "  " * indent
    for name, info in model.model_fields.items():
        if name not in values:
            continue
        if name in docs.section:
            out.extend(
                textwrap.wrap(docs.section[name], LINE_WIDTH, initial_indent=f"{pad}# ", subsequent_indent=f"{pad}# ")
            )
        doc = info.description or docs.doc.get(name, "")
        v = values[name]
        if isinstance(v, BaseModel):
            own = type(v).__dict__.get("__doc__") or ""  # not BaseModel's
            summary = " ".join(inspect.cleandoc(own).split("\n\n")[0].split())
            _emit(out, pad, f"{name}:", doc or summary)
            _render(type(v), {k: getattr(v, k) for k in type(v).model_fields}, indent + 1, (*path, name), out)
        elif (*path, name) in MACHINE_PATHS:
            _emit(out, pad, f"# {name}: {MACHINE_PATHS[(*path, name)]}", doc or "the shipped default")
        else:
            _emit(out, pad, f"{name}: {_scalar(v)}", doc)


def render_defaults() -> str:
    """The text of configs/defaults.yaml for the current models."""
    defaults = {
        name: info.get_default(call_default_factory=True)
        for name, info in PedipushConfig.model_fields.items()
        if name not in SKIPPED
    }
    lines: list[str] = []
    _render(PedipushConfig, defaults, 0, (), lines)
    return HEADER + "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """Write (default) or ``--check`` configs/defaults.yaml."""
    args = sys.argv[1:] if argv is None else argv
    text = render_defaults()
    if args == ["--check"]:
        same = DEFAULTS_FILE.is_file() and DEFAULTS_FILE.read_text() == text
        if not same:
            log.error("%s is out of date: run python -m pedipush.config_defaults", DEFAULTS_FILE)
        return 0 if same else 1
    DEFAULTS_FILE.write_text(text)
    log.info("wrote %s (sim.scene default: %s)", DEFAULTS_FILE, DEFAULT_SCENE)
    return 0


if __name__ == "__main__":
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    raise SystemExit(main())
