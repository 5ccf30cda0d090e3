"""``semmap show``, ``semmap label`` and ``semmap query``: what a saved model holds, names, the way to a place."""
from __future__ import annotations

import json

from ..exceptions import InputError
from .common import echo


def cmd_show(args) -> int:
    from ..core.mapper import SemanticMapper
    from ..views.summary import describe, format_text

    mapper = SemanticMapper.load(args.model)
    if args.place_names:  # every node's name from the place labels (docs/categorizer.md)
        if args.environment is None:
            raise InputError("--place-names needs --environment: the map whose places to name")
        names = mapper.place_names(args.environment)
        if args.json:
            echo(json.dumps({"environment": args.environment, "place_names": names}, indent=1))
        else:
            echo("\n".join(f"{node}\t{'-' if name is None else name}" for node, name in enumerate(names)))
        return 0
    summary = describe(mapper, args.environment)
    if args.json:
        echo(json.dumps(summary, indent=1))
    else:
        echo(format_text(summary, source=args.model))
    return 0


def _place(text: str, option: str = "--place") -> tuple[str, int]:
    env, sep, node = text.rpartition(":")
    if not sep or not env or not node.strip().lstrip("-").isdigit():
        raise InputError(f"{option} {text!r}: expected ENVIRONMENT:NODE, e.g. lab:12")
    return env, int(node)


def _not_served(model) -> None:
    """Refuse at once when ``semmap serve`` holds the model: its page is the writer."""
    from ..core.persistence import lock_note

    note = lock_note(model)
    if note and note.get("url"):
        raise InputError(f"{model} is open in `semmap serve` (pid {note.get('pid', '?')}), the only writer of it "
                         f"while it runs: name places on its page, {note['url']}, or stop it first")


def cmd_label(args) -> int:
    from ..core.mapper import SemanticMapper
    from ..core.persistence import model_lock
    from ..views.summary import format_label

    place = _place(args.place) if args.place is not None else None
    room = _place(args.room, "--room") if args.room is not None else None
    _not_served(args.model)
    with model_lock(args.model, owner="semmap label", timeout=args.wait):
        mapper = SemanticMapper.load(args.model)
        if args.remove:
            done = _remove_labels(mapper, args.cluster, place or room, args.text, kind="room" if room else "place")
        else:
            if args.cluster is not None:
                record = mapper.label(args.cluster, args.text)
            elif room is not None:
                record = mapper.label_room(*room, args.text)
            else:
                record = mapper.label_place(*place, args.text)
            record = next(r for r in mapper.labels() if r["index"] == record["index"])
            done = format_label(record, mapper.names())
        mapper.save(args.model)
    echo(f"{done}; saved {args.model}")
    return 0


def _remove_labels(mapper, cluster, place, text: str, kind: str = "place") -> str:
    """Remove the labels with ``text`` given to that place (or room), or naming (or given to) that cluster."""
    from ..core.naming import label_text

    text = label_text(text)  # no label holds a text the rule refuses
    if place is not None:
        chosen = [r for r in mapper.labels() if r["kind"] == kind and (r["environment"], r["node"]) == place
                  and r["text"] == text]
        where = f"{kind} {place[0]}:{place[1]}"
    else:
        chosen = [r for r in mapper.labels() if r["text"] == text and cluster in (r["cluster"], r["given_to"])]
        where = f"cluster {cluster}"
    if not chosen:
        listed = [f"{r['index']}: {r['text']!r}" for r in mapper.labels()]
        raise InputError(f"no label {text!r} on {where} (labels: {', '.join(listed) if listed else 'none'})")
    for r in chosen:
        mapper.unlabel(r["index"])
    return (f"removed {len(chosen)} label{'s' * (len(chosen) != 1)} {text!r} on {where} "
            f"(number{'s' * (len(chosen) != 1)} {', '.join(str(r['index']) for r in chosen)})")


def _position(text: str):
    parts = text.split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        return [float(parts[0]), float(parts[1])]
    except ValueError:
        raise InputError(f"--from {text!r}: expected X,Y in the map's units, e.g. 3.5,-1.2") from None


def cmd_query(args) -> int:
    from ..core.mapper import SemanticMapper

    mapper = SemanticMapper.load(args.model)
    env = args.environment if args.environment is not None else mapper.environment_
    if env is None:
        raise InputError(f"{args.model} has no environment yet")
    target: str | int = args.to
    names = set(mapper.names().values())
    if args.to.strip() not in names and args.to.strip().isdigit():
        target = int(args.to)  # a cluster id, unless a category carries that name
    m = mapper.maps_.get(env)
    if m is None:
        raise InputError(f"unknown environment {env!r}; known: {list(mapper.maps_)}")
    off_map, reach = False, None
    if args.node is not None:
        start, leg = args.node, 0.0
        nodes, length = mapper.path(env, start, target)
    else:
        position = _position(args.from_)
        _, total = mapper.nearest(env, position, target)   # checks the position
        start = m.nearest_node(position)                   # the node nearest() starts from
        nodes, length = mapper.path(env, start, target)
        leg = total - length
        reach = _reach(m)
        off_map = leg > reach
    centers = m.centers_
    answer = {"environment": env, "to": args.to, "path": nodes, "length": leg + length,
              "start_node": start, "leg_to_start": leg, "off_map": off_map,
              "positions": [[float(centers[j, 0]), float(centers[j, 1])] for j in nodes],
              "name": mapper.name_at(env, nodes[-1]), "cluster": mapper.category_of(env, nodes[-1])}
    if args.json:
        echo(json.dumps(answer, indent=1))
        return 0
    what = f"{args.to.strip()!r}" if isinstance(target, str) else f"category {target}"
    start_text = f"node {start}" if args.node is not None else f"({args.from_}), {leg:.2f} m from node {start},"
    if off_map:  # a start far from every place is most likely a mistake (other units, another map)
        start_text += (f" which is off the map (farther from its nearest node than the map's longest edge, "
                       f"{reach:.2f} m),")
    echo(f"{env}: from {start_text} to {what} at node {nodes[-1]}: {' -> '.join(map(str, nodes))}, "
           f"{leg + length:.2f} m")
    return 0


def cmd_ask(args) -> int:
    """The places whose names would help most (``SemanticMapper.suggest``)."""
    from ..core.mapper import SemanticMapper

    mapper = SemanticMapper.load(args.model)
    questions = mapper.suggest(args.environment, n=args.n)
    if args.json:
        echo(json.dumps({"questions": questions}, indent=1))
        return 0
    if not questions:
        echo(f"{args.model}: no place to ask about" + ("" if mapper.maps_ else " (the model has no map yet)"))
        return 0
    for k, q in enumerate(questions, 1):
        seen = ", ".join(f"{o} {v:.2f}" for o, v in q["objects"]) or "nothing"
        echo(f"{k}. {q['environment']}:{q['node']} at ({q['x']:.2f}, {q['y']:.2f}), seen: {seen}; {q['reason']}")
    first = questions[0]
    echo(f"name one with: semmap label {args.model} --place {first['environment']}:{first['node']} NAME")
    return 0


def _reach(m) -> float:
    """How far from its nodes a position still counts as on the map: the longest edge
    (the widest step between two places the robot made), at least one map unit."""
    import numpy as np

    edges = m.edges_
    if not len(edges):
        return 1.0
    centers = m.centers_
    return max(1.0, float(np.max(np.hypot(*(centers[edges[:, 0]] - centers[edges[:, 1]]).T))))
