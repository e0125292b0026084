"""Shared pieces of the tests (no tests here): ``support.ros`` (node processes, a client
node, a private domain per module), ``support.bags`` (a test publisher, recorder processes,
third-party reader checks). Imported as ``from support.ros import …`` (pytest puts ``test/``
on the path, as it does for ``conftest``)."""
