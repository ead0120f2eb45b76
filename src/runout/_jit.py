"""``jitable``: one source for a function that runs on NumPy arrays and inside compiled code.

A decorated function stays an ordinary Python function (NumPy arrays in, arrays out).  When
the compiled batch stepper (:mod:`runout.stepper`) loads Numba, every function decorated
so far, and every one decorated after, is registered with ``numba.extending.register_jitable``
so that compiled code can call it on scalars.  A single run never imports Numba.
"""

from __future__ import annotations

_PENDING: list = []
_REGISTER = None  # registers with numba.extending.register_jitable, once Numba is loaded


def jitable(fn=None, *, inline: bool = True):
    """Mark ``fn`` as callable from compiled code (registered when Numba loads).

    ``inline``: inlined at Numba's IR level into each compiled caller (the force kernels and
    path averages of the hot loop, where a call between separately compiled functions with
    array arguments costs about as much as the kernel itself); ``False`` for rarely called
    rules, which would only lengthen compilation.
    """
    if fn is None:
        return lambda f: jitable(f, inline=inline)
    if _REGISTER is None:
        _PENDING.append((fn, inline))
    else:
        _REGISTER(fn, inline)
    return fn


def enable_numba():
    """Import Numba and register every function marked :func:`jitable` (idempotent)."""
    global _REGISTER
    if _REGISTER is None:
        from numba.extending import register_jitable

        # inlined at Numba's IR level into the compiled caller: a call between separately
        # compiled functions with array arguments costs about as much as the kernel itself
        def register(fn, inline):
            return register_jitable(inline="always" if inline else "never")(fn)

        for fn, inline in _PENDING:
            register(fn, inline)
        _PENDING.clear()
        _REGISTER = register
