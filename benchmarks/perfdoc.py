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


def command_line(description, key, heading, section, **defaults):
    """A benchmark's command line: an integer option per ``defaults`` (name -> default)
    and ``--write``. Prints ``section(args)`` and, with ``--write``, puts it in its block."""
    import argparse

    parser = argparse.ArgumentParser(description=description)
    for name, default in defaults.items():
        parser.add_argument(f"--{name}", type=int, default=default)
    parser.add_argument("--write", action="store_true", help="update docs/performance.md")
    args = parser.parse_args()
    text = section(args)
    print(text)
    if args.write:
        print(f"\nwrote {write_section(key, heading, text)}")
