"""A small document model for the sweep report: blocks rendered to Markdown and to HTML."""
from __future__ import annotations

import html
from dataclasses import dataclass

import numpy as np
import pandas as pd


@dataclass(frozen=True)
class Block:
    """``kind`` is 'heading' (text, level), 'text', 'table' (a DataFrame) or 'image' (path, alt)."""

    kind: str
    content: object
    level: int = 2
    alt: str = ""


def cell(value) -> str:
    """A table cell: floats with 4 significant digits, NaN/None as a dash."""
    if value is None or (isinstance(value, float) and not np.isfinite(value)):
        return "-"
    if isinstance(value, (float, np.floating)):
        return f"{value:.4g}"
    return str(value)


def markdown_table(frame: pd.DataFrame) -> str:
    head = "| " + " | ".join(map(str, frame.columns)) + " |"
    rule = "|" + "|".join("---" for _ in frame.columns) + "|"
    rows = ["| " + " | ".join(cell(v).replace("|", "/").replace("\n", " ") for v in row) + " |"
            for row in frame.itertuples(index=False)]
    return "\n".join([head, rule, *rows])


def to_markdown(blocks: list[Block]) -> str:
    out = []
    for b in blocks:
        if b.kind == "heading":
            out.append("#" * b.level + " " + str(b.content))
        elif b.kind == "table":
            out.append(markdown_table(b.content))
        elif b.kind == "image":
            out.append(f"![{b.alt}]({b.content})")
        else:
            out.append(str(b.content))
    return "\n\n".join(out) + "\n"


def to_html(blocks: list[Block], title: str) -> str:
    out = [f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>",
           "<style>body{font-family:sans-serif;max-width:1100px;margin:auto}table{border-collapse:"
           "collapse}td,th{border:1px solid #ccc;padding:3px 6px;font-size:90%}img{max-width:100%}"
           "</style></head><body>"]
    for b in blocks:
        if b.kind == "heading":
            out.append(f"<h{b.level}>{html.escape(str(b.content))}</h{b.level}>")
        elif b.kind == "table":
            frame = b.content.map(cell) if hasattr(b.content, "map") else b.content.applymap(cell)
            out.append(frame.to_html(index=False, escape=True))
        elif b.kind == "image":
            out.append(f"<p><img src='{html.escape(str(b.content))}' alt='{html.escape(b.alt)}'></p>")
        else:
            out.append(f"<p>{html.escape(str(b.content))}</p>")
    return "\n".join(out + ["</body></html>"]) + "\n"
