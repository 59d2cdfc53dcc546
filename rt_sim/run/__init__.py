"""Running a flight: the one frame loop and what plugs into it.

``loop`` (the frame loop and its sources), ``ports`` (the flight software in this process or
behind the link), ``clock``, ``fused`` (the loop as one numba kernel: the batch fast path),
``flight`` (``FlightRecord``, ``fly_batch``), ``wiring`` (mode -> source, port, clock: the
one place a mode is wired), ``linked`` (realtime and lockstep; ``linked_session``),
``fsw_process`` (the flight-software process rtsim starts), ``options`` (``FlyOptions``,
``LinkOptions``), ``summary`` (the thesis's numbers of a flight), ``outcome`` (outcome and
exit status).
"""
