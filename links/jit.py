"""How every numba kernel of both processes is compiled: ``@njit(**KERNEL)``.

``error_model="numpy"``: a float division by zero gives IEEE inf or nan instead of raising
ZeroDivisionError. With numba's default ("python") every division carries a zero test and an
exception path, which keeps LLVM from scheduling the arithmetic around it: the plant frame
and the batch flight were ~9 % slower. Results are otherwise bit-identical (the thesis
campaign's CSVs and a 300-run Monte Carlo compared byte for byte). No kernel relies on the
exception: a plant state that goes non-finite is a flight fault (rt_sim/run/flight.py), and
the flight software's divisions are guarded.

No ``fastmath``: it would let LLVM reorder floating-point arithmetic, and the regression tests
compare flights to recorded ones bit for bit.

A plain dict, so importing it imports nothing (flight_sw/_numba_cache.py must run before
numba is first imported); editing it recompiles every kernel, since every kernel source
imports this module (the cache is keyed on them).
"""

KERNEL = {"cache": True, "error_model": "numpy"}
