"""The co-simulation engine: one edition-neutral component with an adapter per FMI edition,
the model-description reader, and the master that runs a scenario.

=========================  ==============================================================
module                     concept
=========================  ==============================================================
``component``              the edition-neutral component (bind, initialise, exchange, state)
``fmi2``, ``fmi3``         the adapters, one per FMI edition
``modeldesc``              the one model-description reader (both editions)
``exchange``               the exchange buffer's views, the String table, typed exchange
``faults``                 the one place a status becomes a fault
``logger``                 the FMU log messages
``pool``                   extracted FMUs and reusable instances (:class:`InstancePool`)
``options``                :class:`RunOptions` (how to step; never what is computed)
``stop``                   stop requests from signals (:class:`StopControl`)
``wiring``                 the exchange buffer's layout and the connections
``initialise``             Initialisation Mode and its order
``steppers``               one base step: compiled helper, Gauss–Seidel, Jacobi, paced
``loop``                   the clock, the events and the step loop
``sizing``                 the recording's size against free disk and memory
``run``                    :func:`run`: a scenario from start to results
=========================  ==============================================================

This package imports nothing at import time, so :mod:`cosim.engine.scenario` can use
:mod:`cosim.engine.modeldesc` while :mod:`cosim.engine.run` uses :mod:`cosim.engine.scenario`
(no import cycle).
"""
