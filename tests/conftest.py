"""Test-session setup: single-threaded BLAS.

The library's linear systems are small; on this 2-core machine OpenBLAS threads only add
overhead, and under load they slow tiny factorisations by orders of magnitude
(conductor_cli/families.py explains). Library entry points limit threads themselves; tests
also call lower-level pieces directly, so the whole session runs single-threaded: the
package is imported before numpy, so OpenBLAS starts with one thread, as in the CLI and its
workers (conductor_cli/__init__.py: the same bits on every backend). The limit below acts
only when a plugin loaded numpy first (then the start could not be set).
"""

from threadpoolctl import threadpool_limits  # (it does not load numpy)

import conductor_cli  # noqa: F401  (before numpy: BLAS starts single-threaded, as in every job)

_LIMIT = threadpool_limits(limits=1)
