"""Compiled parts of the application (optional CPython extensions; everything also runs in Python).

``_jerk`` (``jerk.c``): the jerk filter's loop, :func:`wetclutch.kpis.lfilter` of a 2nd-order
filter (three coefficients), in the Python loop's order of operations and compiled without
contraction into FMAs (``-ffp-contract=off``, setup.py), so its values are the Python loop's to
the bit (tests/wetclutch/test_jerk_filter.py): 15,000 samples in about 0.05 ms instead of 1.7 ms,
a fifth of the co-simulated downshift's KPIs on the standalone FMUs (issue 26 item 6).
"""


def jerk_loop():
    """The compiled jerk filter loop ``wetclutch.native._jerk`` (``lfilter2(b0, b1, b2, a1, a2, x,
    out)``), or None where it is not built (no C compiler at install)."""
    try:
        from . import _jerk
    except ImportError:
        return None
    return _jerk
