"""Write a benchmark's figures into its own marked section of docs/performance.md."""

from pathlib import Path

DOC = Path(__file__).resolve().parents[1] / "docs" / "performance.md"


def write_section(key, heading, section):
    """Replace the block between ``<!-- key: begin -->`` and ``<!-- key: end -->``.

    A missing block is appended under ``## heading``. Returns the path written.
    """
    begin, end = f"<!-- {key}: begin -->", f"<!-- {key}: end -->"
    text = DOC.read_text()
    block = f"{begin}\n{section}\n{end}"
    if begin in text:
        head, rest = text.split(begin, 1)
        text = head + block + rest.split(end, 1)[1]
    else:
        text = text.rstrip() + f"\n\n## {heading}\n\n" + block + "\n"
    DOC.write_text(text)
    return DOC
