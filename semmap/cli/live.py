"""The live outputs a command can be asked for: the web page (``--serve``), MCAP, ROS 2 bags, Foxglove."""
from __future__ import annotations

import contextlib
from pathlib import Path

from ..exceptions import InputError
from .common import echo, token_of


def live_outputs(args, model_path: Path, owner: str, stack: contextlib.ExitStack) -> list:
    """The web page asked for on the command line (``--serve``), closed by ``stack``.
    The command holds the model file's lock while it serves."""
    from ..views.live import close_all

    outputs: list = []
    stack.callback(close_all, outputs)
    if getattr(args, "serve", None):
        from ..core.persistence import holds_lock, model_lock
        from ..views.app import parse_address, require_app, start_page

        require_app()
        host, port = parse_address(args.serve)
        if getattr(args, "foxglove", False) and port == args.port:
            raise InputError(f"--serve and --foxglove both want port {port}: give one of them another port "
                             "(--serve [HOST:]PORT, --port PORT)")
        model_path.parent.mkdir(parents=True, exist_ok=True)
        if not holds_lock(model_path):  # semmap map holds it already, from reading to saving
            stack.enter_context(model_lock(model_path, owner=owner))
        outputs.append(start_page(None, model_path, host, port, token_of(args), echo,
                                  allowed_hosts=getattr(args, "allowed_host", ())))
    return outputs


def end_live(page: list, viewers: list) -> None:
    """After the input's end: the page (and a Foxglove server) keep serving until
    Ctrl-C; then recorders complete their files."""
    if page:
        from ..views.app import wait_for_interrupt

        wait_for_interrupt(echo)
        finish_outputs(viewers, KeyboardInterrupt())  # files complete, servers closed
    else:
        finish_outputs(viewers)


def viewer_outputs(args, environment=None, frame: str = "map") -> list:
    """The live outputs asked for on the command line (MCAP, ROS 2 bag, Foxglove server),
    in the coordinate frame ``frame`` (the input's)."""
    if not (getattr(args, "mcap", None) or getattr(args, "ros2_bag", None) or getattr(args, "foxglove", False)):
        return []
    from ..views.viewers import open_outputs

    outputs = open_outputs(mcap=getattr(args, "mcap", None), mcap_images=getattr(args, "mcap_images", False),
                           ros2_bag=getattr(args, "ros2_bag", None),
                           foxglove_port=args.port if getattr(args, "foxglove", False) else None,
                           environment=environment, frame=frame,
                           ros2_distro=getattr(args, "ros2_distro", None) or "jazzy")
    for out in outputs:
        if getattr(out, "url", None):
            echo(f"Foxglove: open {out.url} (Open connection > Foxglove WebSocket), 3D panel, "
                 f"display frame {frame!r}")
    return outputs


def finish_outputs(outputs: list, error: BaseException | None = None) -> None:
    """Complete files after the input's end or Ctrl-C, removed partial files after
    an error; a live server keeps serving until Ctrl-C after the input's end."""
    if outputs:
        from ..views.viewers import finish_outputs

        finish_outputs(outputs, error, echo=echo)


@contextlib.contextmanager
def following(outputs: list):
    """Outputs that follow a piece of work: on an error or Ctrl-C they are finished
    at once (:func:`finish_outputs`); after success the caller finishes them."""
    try:
        yield outputs
    except BaseException as exc:
        finish_outputs(outputs, exc)
        raise
