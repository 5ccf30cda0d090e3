"""``semmap compile``: the kernels compiled ahead of time."""
from __future__ import annotations

from .common import echo


def cmd_compile(args) -> int:
    from ..kernels import compiled
    from ..tools import compile_kernels

    if args.background:  # started by a process that found no compiled kernels
        return compile_kernels.background(args.folder or compiled.writable_folder())
    if args.status:
        st = compiled.status()
        if st["state"] == "current":
            echo(f"compiled kernels: {st['module']} (current: for these sources, this Python, numpy and CPU)")
        elif st["state"] == "disabled":
            echo(f"compiled kernels: not used ({compiled.ENV_DISABLE} is set); numba's JIT compiles them")
        elif st["state"] == "compiling":
            echo(f"compiled kernels: being compiled in the background (process {st['pid']}); until they are "
                 "written, numba's JIT runs them")
        elif st["state"] == "failed":
            echo(f"compiled kernels: none; the last compile failed ({st['error']}); numba's JIT runs them "
                 "(`semmap compile` tries again)")
        else:
            echo("compiled kernels: none for these sources on this machine; numba's JIT runs them, and the "
                 "next process to call a kernel starts compiling them (or run `semmap compile`)")
        for path in st["stale"]:
            echo(f"not current (other sources, Python, numpy or CPU; never loaded): {path}")
        echo("looked in: " + ", ".join(st["folders"]))
        return 0
    if args.wait:
        compile_kernels.wait(progress=echo)
        st = compiled.status()
        echo(f"compiled kernels: {st['module']}" if st["module"] else f"compiled kernels: none ({st['state']})")
        return 0 if st["module"] or st["state"] == "disabled" else 1
    if not args.force:
        compile_kernels.wait(progress=echo)  # one started in the background: its module, not a second compile
        existing = compiled.module_path()
        if existing is not None:
            echo(f"the compiled kernels are up to date: {existing} (--force compiles them again)")
            return 0
    key = compiled.module_key()
    for folder in compiled.cache_folders():
        compiled.failure_path(folder, key).unlink(missing_ok=True)  # tried again here, in the foreground
    path = compile_kernels.build(progress=echo)
    echo(f"every process now runs the kernels from {path.name} without importing numba")
    return 0
