"""References θ_d sampled at the control tick, without ROS: generators (:mod:`.generators`),
streamed knots (:mod:`.stream`), joint trajectories as joint_trajectory_controller runs them
(:mod:`.trajectory`) and the loop's source that picks among them (:mod:`.source`)."""
