"""``semmap compile``: the kernels compiled ahead of time."""
from __future__ import annotations

from .common import echo


def cmd_compile(args) -> int:
    from ..kernels import compiled
    from ..tools.compile_kernels import build

    if args.status:
        st = compiled.status()
        if st["module"]:
            echo(f"compiled kernels: {st['module']}")
        elif st["disabled"]:
            echo(f"compiled kernels: not used ({compiled.ENV_DISABLE} is set); numba's JIT compiles them")
        else:
            echo("compiled kernels: none for these sources on this machine; numba's JIT compiles them "
                   "in each process (run `semmap compile`)")
        echo("looked in: " + ", ".join(st["folders"]))
        return 0
    existing = compiled.module_path() if not args.force else None
    if existing is not None:
        echo(f"the compiled kernels are up to date: {existing} (--force compiles them again)")
        return 0
    path = build(progress=echo)
    echo(f"every process now runs the kernels from {path.name} without importing numba")
    return 0
