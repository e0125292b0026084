"""Transport latency between a controller and its plant: the models (:mod:`.model`), the pure
delay line both the in-process loop and the lockstep plant run (:mod:`.delay_line`), and the
latencies of a recorded run (:mod:`.from_bag`)."""
