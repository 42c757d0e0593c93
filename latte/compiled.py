"""Every compiled (numba) kernel of the library, compiled or loaded from numba's cache at once.

A fresh install compiles them in some seconds; ``make install`` and ``latte serve`` run
:func:`warm_up` so that neither the page's first frame (the ground) nor its first click
(one-click) waits for the compiler.
"""

from __future__ import annotations


def warm_up() -> None:
    """Compile or load the ground's kernels first (every frame served needs them), then one-click's."""
    from latte import ground_kernels, oneclick

    ground_kernels.warm_up()
    oneclick.warm_up()
