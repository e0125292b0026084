"""The real-time rig of the DDS tests (no tests here): plant and controller settings of a
1 kHz wall-clock loop."""

from __future__ import annotations

COMMAND_TIMEOUT = 0.1

# A real-time loop is set up as a real-time host sets up its control loop: SCHED_FIFO threads
# (ros2_control's update loop), plant and controller on cores of their own (this machine has
# two), and the CPUs held out of idle states while it runs (cpu_dma_latency 0, as cyclictest
# does). On this VM the last one matters most: it cut the plant's tick lateness p99 from
# 0.1–2 ms to ~70 µs and the hypervisor's steal during a run from 10–200 ticks to 1–9.
NO_IDLE = {'cpu_dma_latency': 0}

REALTIME = {'mode': 'realtime', 'command_timeout': COMMAND_TIMEOUT, 'wait_for_subscribers': 1}


PLANT_RT = {'thread_priority': 50, 'cpu_affinity': [0], **NO_IDLE}


CONTROLLER_RT = {'thread_priority': 50, 'cpu_affinity': [1], **NO_IDLE}


# The live loop adds its transport latency (state → command ~0.25 ms median here) to the
# one-period delay of the time-delay estimate, which lowers the bound on M̄/M. At the paper's
# M̄ = 0.5 (80 % of the zero-latency bound 0.625) the loop chatters at the friction reversals
# (measured 1.5–2.6× the lockstep RMS, hundreds of saturated ticks); at 0.3 it tracks as in
# lockstep (1.00×). Both runs use the same M̄.
M_BAR = [0.3]


