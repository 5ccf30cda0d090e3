"""``semmap serve``: a saved model's page, and the only writer of its file while it runs."""
from __future__ import annotations

from .common import echo, token_of


def cmd_serve(args) -> int:
    """Serve a saved model's page; the only writer of the file while it runs."""
    from ..core.mapper import SemanticMapper
    from ..core.persistence import model_lock, note_on_lock
    from ..core.validation import existing_file
    from ..views.app import parse_address, require_app, start_page, wait_for_interrupt

    require_app()
    host, port = parse_address(f"[{args.host}]:{args.port}" if ":" in args.host else f"{args.host}:{args.port}")
    token = token_of(args)
    model_path = existing_file(args.model, "model file")  # before the lock, which would leave MODEL.lock behind
    with model_lock(model_path, owner="semmap serve"):
        mapper = SemanticMapper.load(model_path)
        server = start_page(mapper, model_path, host, port, token, echo, allowed_hosts=args.allowed_host)
        # where another command that finds the file locked sends the person (never the token)
        note_on_lock(model_path, url=server.address)  # the address only: the token is written nowhere
        try:
            echo(f"serving {model_path}: {len(mapper.maps_)} environments, "
                   f"{mapper.model_.n_clusters_} place categories; every label is saved to it")
            wait_for_interrupt(echo)
        finally:
            server.close()
    return 0
