"""Shared pieces of the tests (no tests here): ``support.ros`` (node processes, a client
node, a private domain per module), ``support.bags`` (a test publisher, recorder processes,
third-party reader checks), ``support.jtc_model`` (joint_trajectory_controller written from
its source, the reference of the trajectory tests). Imported as ``from support.ros import …``
(pytest puts ``test/`` on the path, as it does for ``conftest``)."""
