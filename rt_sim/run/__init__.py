"""Running a flight: the one frame loop and what plugs into it.

``executive`` (the loop, its ports and the flight record), ``fused`` (the loop as one numba
kernel: the batch fast path), ``linked`` (the flight software as another process over
zenoh: realtime and lockstep), ``summary`` (the thesis's numbers of a flight), ``outcome``
(a flight's outcome and exit status).
"""
