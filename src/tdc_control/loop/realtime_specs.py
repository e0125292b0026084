"""The real-time parameters both nodes take (``thread_priority``, ``cpu_affinity``,
``cpu_dma_latency``) and the controller's input busy poll (``realtime.busy_poll``: its input
thread polls for the next state for that long after each command instead of sleeping, trading
one core for the wake-up from idle), declared once; :mod:`tdc_control.ros.realtime` applies
them."""

from __future__ import annotations

from tdc_control.params import ParamSpec

THREAD_PRIORITY_SPEC = ParamSpec(
    'thread_priority', 0, 'integer',
    'SCHED_FIFO priority (1–99) of the per-tick threads, as ros2_control gives its update '
    'loop; 0: the normal scheduler. Needs CAP_SYS_NICE (or root); without it a warning.',
    min_value=0, max_value=99, read_only=True)


CPU_AFFINITY_SPEC = ParamSpec(
    'cpu_affinity', [], 'integer_array',
    "CPU cores this node runs on (all its threads, DDS ones included), as ros2_control's "
    'cpu_affinity; empty: any core. Keeps a real-time loop off the cores of its peers.',
    read_only=True)


CPU_DMA_LATENCY_SPEC = ParamSpec(
    'cpu_dma_latency', -1, 'integer',
    "PM QoS limit (µs) on the CPUs' wake-up latency, held through /dev/cpu_dma_latency "
    'while the node runs (as cyclictest does): 0 keeps the CPUs out of idle states, so a '
    'message or timer wakes its thread without the idle-exit delay; -1: leave it alone. '
    'Needs write access to the device (root); without it a warning.',
    min_value=-1, max_value=2_000_000_000, read_only=True)


REALTIME_SPECS: tuple[ParamSpec, ...] = (THREAD_PRIORITY_SPEC, CPU_AFFINITY_SPEC,
                                         CPU_DMA_LATENCY_SPEC)

BUSY_POLL_SPEC = ParamSpec(
    'realtime.busy_poll', 0.0, 'double',
    'After each command the input thread polls for the next state without sleeping for up '
    'to this long (s), or until the state comes, so its core never idles (and never pays '
    'the idle-exit delay) between states. Costs one core: the thread spins at 100 % for '
    'that long after every command (busy_poll ≥ the period: the whole time). 0: wait '
    'sleeping (the default).', ge=0.0, le=1.0, read_only=True)
