"""Result tables: the one layout every kind, method and export shares."""


def table(columns, rows):
    """A ``{"columns": [...], "rows": [[...]]}`` table."""
    return {"columns": list(columns), "rows": [list(r) for r in rows]}
