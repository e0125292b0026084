"""The control loop of ``tdc_controller`` without ROS (:mod:`.control_loop`), and what it is
made of: its configuration (:mod:`.config`, :mod:`.node_specs`, :mod:`.validation`), the
samples it takes (:mod:`.envelope`), its supervisor (:mod:`.supervisor`), what it counts and
reports (:mod:`.stats`, :mod:`.tick_record`, :mod:`.health`, :mod:`.state_layout`)."""
