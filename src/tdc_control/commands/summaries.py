"""The one-line summary of each ``tdc`` command (no imports): ``tdc --help`` lists them
without importing any command's module; each module's parser takes its help from here."""

SUMMARIES: dict[str, str] = {
    'sim': 'run a law on a plant in-process (deterministic) and print the tracking summary',
    'campaign': ('run a grid of tdc sim runs times seeded random samples on a local pool or a '
                 'Dask cluster: results.parquet, summary, picture, rerun'),
    'gains': ('convert TDCIM gains (M̄, K_D, K_P) to iPID gains (K, T_D, T_I) by Table 1, or back'
              ' with --from-ipid'),
    'bag': 'record, play, inspect and recover rosbag2 (MCAP) bags',
    'plot': 'plot reference/position, tracking error and effort from one or more bags',
    'rerun': ("feed a bag's joint_states through a law in-process and compare its efforts with "
              'the recorded ones'),
    'analyze': ('discrete stability of a configured loop: margins, critical b̂ or M̄/M, closed-'
                'loop poles, sweeps, Nyquist plot'),
    'tune': ('choose a diagonal M̄ that keeps the linearised coupled loop stable with a margin '
             'over a region, a payload range and a latency; print a params YAML'),
    'demo': ('run plant and controller as ROS 2 processes in lockstep, compare with the in-'
             'process simulation and plot'),
    'view': 'live view: bridge the topics of the loop onto a Foxglove WebSocket server',
}
