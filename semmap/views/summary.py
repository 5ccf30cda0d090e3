"""What a saved model holds, for people (``semmap show``) and programs (``--json``).

:func:`describe` gathers the environments, the place categories with their names,
node counts and characteristic objects, and every label with what it names now;
:func:`format_text` lays that out as plain text; :func:`label_note` is the one
phrase that says what a label does now (shared by ``show``, ``label`` and figures).
"""
from __future__ import annotations

__all__ = ["describe", "format_text", "label_note", "format_label", "label_notes"]


def describe(mapper, environment: str | None = None) -> dict:
    """A plain-dict summary of ``mapper`` (of one environment's nodes if given).

    Examples
    --------
    >>> from semmap import SemanticMapper
    >>> sm = SemanticMapper("A")
    >>> sm.new_environment("lab")
    'lab'
    >>> sm.observe_many([[2.0 * x, 0.0] for x in range(5)], [[0.9, 0.0, 0.0]] * 3 + [[0.0, 0.0, 0.8]] * 2)
    4
    >>> summary = describe(sm)
    >>> [e["name"] for e in summary["environments"]], [c["nodes"] for c in summary["categories"]]
    (['lab'], [3, 2])
    """
    snap = mapper.snapshot(environment) if environment is not None else mapper.snapshot()
    envs = [{"name": name, "nodes": nodes, "edges": edges, "current": name == snap.current_environment}
            for name, (nodes, edges) in snap.environments.items() if environment in (None, name)]
    categories = [{"id": c.id, "name": c.name, "nodes": c.nodes if environment is None else c.nodes_here,
                   "objects": c.objects} for c in snap.categories]
    current = {c["id"] for c in categories}
    labels = [dict(r) for r in snap.labels]
    for r in labels:
        r["given_to_gone"] = r["given_to"] is not None and r["given_to"] not in current
    return {"environments": envs, "categories": categories, "labels": labels,
            "n_transitions": snap.n_transitions, "n_environments": len(snap.environments),
            "object_names": list(snap.object_names) if snap.named_objects else None, "scope": environment}


def label_note(record: dict, names: dict[int, str]) -> str:
    """What a label (a record of ``SemanticMapper.labels()``) does now, in words.

    Examples
    --------
    >>> from semmap import SemanticMapper
    >>> sm = SemanticMapper("A")
    >>> sm.new_environment("lab")
    'lab'
    >>> sm.observe_many([[2.0 * x, 0.0] for x in range(5)], [[0.9, 0.0, 0.0]] * 3 + [[0.0, 0.0, 0.8]] * 2)
    4
    >>> label_note(sm.label(1, "kitchen"), sm.names())
    'names cluster 1'
    """
    if record["status"] == "unanchored":
        return (f"names nothing: cluster {record['given_to']} was already gone in an older file; "
                "give it again to a place, or remove it")
    if record["kind"] in ("place", "room"):  # a place or a room is called so, whatever its category is named
        where = f"{record['environment']}:{record['node']}"
        note = f"names place {where}" if record["kind"] == "place" else f"names the room around {where}"
        category = names.get(record["cluster"])
        note += f"; in category {record['cluster']}" + (f", which is named {category!r}" if category else "")
        return note
    note = f"names cluster {record['cluster']}"
    if record["status"] == "outvoted":
        note += f" (outvoted: that cluster is named {names.get(record['cluster'])!r})"
    given = record["given_to"]
    if given is not None and given != record["cluster"]:
        gone = record.get("given_to_gone")
        note += f"; given to cluster {given}" + (", which is gone" if gone else "")
    return note


def label_notes(mapper) -> list[str]:
    """One phrase per label that is not shown as a name now (outvoted, unanchored)
    or whose cluster is gone: for figures, so no name a person gave is hidden.

    Examples
    --------
    >>> from semmap import SemanticMapper
    >>> sm = SemanticMapper("A")
    >>> sm.new_environment("lab")
    'lab'
    >>> sm.observe_many([[2.0 * x, 0.0] for x in range(5)], [[0.9, 0.0, 0.0]] * 3 + [[0.0, 0.0, 0.8]] * 2)
    4
    >>> _ = sm.label(1, "kitchen"), sm.label_place("lab", 4, "office")  # the latest wins the tie
    >>> label_notes(sm)
    ["'kitchen': outvoted, cluster 1 is named 'office'"]
    """
    snap = mapper.snapshot()
    records, names = snap.labels, snap.names
    current = {c.id for c in snap.categories}
    notes = []
    for r in records:
        gone = r["given_to"] is not None and r["given_to"] not in current
        if r["status"] == "outvoted":
            notes.append(f"{r['text']!r}: outvoted, cluster {r['cluster']} is named {names[r['cluster']]!r}")
        elif r["status"] == "unanchored":
            notes.append(f"{r['text']!r}: names nothing, its cluster {r['given_to']} was gone in an older file")
        elif gone:
            notes.append(f"{r['text']!r}: given to cluster {r['given_to']} (gone), names cluster {r['cluster']}")
    return notes


def format_label(record: dict, names: dict[int, str]) -> str:
    """One line for a label: its number, text, what it was given to and what it does now.

    Examples
    --------
    >>> from semmap import SemanticMapper
    >>> sm = SemanticMapper("A")
    >>> sm.new_environment("lab")
    'lab'
    >>> sm.observe_many([[2.0 * x, 0.0] for x in range(5)], [[0.9, 0.0, 0.0]] * 3 + [[0.0, 0.0, 0.8]] * 2)
    4
    >>> format_label(sm.label(1, "kitchen"), sm.names())
    "label 0: 'kitchen' on cluster 1 -- names cluster 1"
    """
    where = (f"{record['kind']} {record['environment']}:{record['node']}" if record["kind"] in ("place", "room")
             else f"cluster {record['given_to']}")
    return f"label {record['index']}: {record['text']!r} on {where} -- {label_note(record, names)}"


def _table(rows: list[list[str]], right: set[int] = frozenset()) -> list[str]:
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    return ["  " + "  ".join(c.rjust(w) if i in right else c.ljust(w) for i, (c, w) in enumerate(zip(r, widths))).rstrip()
            for r in rows]


def format_text(summary: dict, source: str = "model") -> str:
    """The summary as text: environments, categories, labels.

    Examples
    --------
    >>> from semmap import SemanticMapper
    >>> sm = SemanticMapper("A")
    >>> sm.new_environment("lab")
    'lab'
    >>> sm.observe_many([[2.0 * x, 0.0] for x in range(5)], [[0.9, 0.0, 0.0]] * 3 + [[0.0, 0.0, 0.8]] * 2)
    4
    >>> print(format_text(describe(sm)).splitlines()[0])
    model: 1 environment, 2 place categories, 0 labels, 4 transitions learned
    """
    envs, cats, labels = summary["environments"], summary["categories"], summary["labels"]
    names = {c["id"]: c["name"] for c in cats if c["name"] is not None}
    n_envs = summary.get("n_environments", len(envs))  # the model's, also when one environment is shown
    lines = [f"{source}: {n_envs} environment{'s' * (n_envs != 1)}, {len(cats)} place "
             f"categor{'ies' if len(cats) != 1 else 'y'}, {len(labels)} label{'s' * (len(labels) != 1)}, "
             f"{summary['n_transitions']} transitions learned"]
    lines.append("environments:")
    if envs:
        lines += _table([["name", "nodes", "edges", ""]]
                        + [[e["name"], str(e["nodes"]), str(e["edges"]), "(current)" if e["current"] else ""]
                           for e in envs], right={1, 2})
    else:
        lines.append("  none yet")
    scope = f"nodes in {summary['scope']}" if summary["scope"] else "nodes"
    lines.append("categories:")
    if cats:
        lines += _table([["id", "name", scope, "characteristic objects (center values)"]]
                        + [[str(c["id"]), c["name"] or "-", str(c["nodes"]),
                            ", ".join(f"{o} {v:.2f}" for o, v in c["objects"]) or "-"] for c in cats],
                        right={0, 2})
    else:
        lines.append("  none yet (the robot has not left its first place)")
    lines.append("labels:")
    if labels:
        lines += ["  " + format_label(r, names)[len("label "):] for r in labels]
    else:
        lines.append("  none (name a place: semmap label MODEL --place ENV:NODE TEXT; semmap ask MODEL says which)")
    return "\n".join(lines)
