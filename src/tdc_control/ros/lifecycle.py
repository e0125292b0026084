"""A managed (``rclpy.lifecycle``) node whose configuration is its checked parameters.

The ROS 2 node lifecycle (design article "Managed nodes"; rclpy's
:class:`~rclpy.lifecycle.LifecycleNode`, which also serves ``~/change_state``,
``~/get_state``, ``~/get_available_states``, ``~/get_available_transitions``,
``~/get_transition_graph`` and publishes ``~/transition_event``) mapped onto four hooks a
node implements:

- ``_configure()`` (configuring: build everything from the present parameters; a
  :class:`~tdc_control.params.ConfigError` fails the transition, the reason logged and kept
  in :attr:`ManagedNode.transition_error`, the node left unconfigured, everything built so
  far released);
- ``_activate()`` / ``_deactivate()`` (around enabling / disabling the node's
  :class:`~rclpy.lifecycle.LifecyclePublisher` s);
- ``_release()`` (cleaning up, shutting down, error processing, the process's end: undo
  ``_configure``; safe to call at any time, also twice).

Any other exception in a hook is logged with its traceback and is the transition's ERROR:
rclpy then runs error processing (``_release``) and the node is unconfigured again (rclpy
itself swallows the exception without a word).

``autostart`` (read-only, default true: :data:`~tdc_control.loop.node_specs.AUTOSTART_SPEC`)
configures and activates the node in its constructor, so it behaves as an unmanaged node:
a configuration error is then raised from the constructor (one line, exit code 2 through
:func:`~tdc_control.ros.params.run_node`) instead of being logged. With autostart false a
parameter override that breaks its rule does not stop the process: the default is declared
(:func:`~tdc_control.ros.params.declare_specs` with ``refused``) and configure fails naming
the override until the parameter is set.
"""

from __future__ import annotations

import traceback
from collections.abc import Callable, Iterable
from typing import Any

from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.parameter import Parameter

from tdc_control.loop.node_specs import AUTOSTART_SPEC
from tdc_control.params import ConfigError, Params, ParamSpec
from tdc_control.ros.params import CheckedParameters, declare_specs

SUCCESS = TransitionCallbackReturn.SUCCESS
FAILURE = TransitionCallbackReturn.FAILURE
ERROR = TransitionCallbackReturn.ERROR


class ManagedNode(LifecycleNode, CheckedParameters):
    """See the module docstring. Subclasses declare their parameters with
    :meth:`declare_managed` and implement the four hooks."""

    def __init__(self, node_name: str, **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        self.transition_error = ''          # why the last transition failed ('' if none)
        self._refused: dict[str, ConfigError] = {}
        self._autostarting = False
        self.autostart = bool(declare_specs(self, [AUTOSTART_SPEC],
                                            complete=False)[AUTOSTART_SPEC.name])

    def declare_managed(self, specs: Iterable[ParamSpec]) -> Params:
        """Declare ``specs`` (the last declaration of the node); with autostart a bad
        override raises as for an unmanaged node, without it the default is declared and
        configure fails naming the override until it is set."""
        params = declare_specs(self, specs, refused=None if self.autostart else self._refused)
        # A refused override is cured by setting the parameter; post-set: it was accepted.
        # (Registered now: rclpy runs post-set callbacks on declaration too.)
        self.add_post_set_parameters_callback(self._forget_refused)
        return params

    def start(self) -> None:
        """The end of the subclass's constructor: with ``autostart`` configure and
        activate now; a configuration error is raised (the process's start-up error)."""
        if not self.autostart:
            self.get_logger().info('unconfigured (autostart false): waiting for '
                                   'configure on ~/change_state')
            return
        self._autostarting = True
        try:
            if self.trigger_configure() != SUCCESS:
                raise ConfigError(self.transition_error or 'configure failed')
            if self.trigger_activate() != SUCCESS:
                raise RuntimeError(f'activate failed: {self.transition_error}')
        finally:
            self._autostarting = False

    @property
    def lifecycle_state(self) -> str:
        """The present state's label (``unconfigured``, ``inactive``, ``active``, …)."""
        return str(self._state_machine.current_state[1])

    # ------------------------------------------------------------------ hooks
    def _configure(self) -> None:
        raise NotImplementedError

    def _activate(self) -> None:
        raise NotImplementedError

    def _deactivate(self) -> None:
        raise NotImplementedError

    def _release(self) -> None:
        raise NotImplementedError

    # ------------------------------------------------------------------ transitions
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        def configure() -> None:
            if self._refused:
                name, exc = next(iter(self._refused.items()))
                raise ConfigError(f'{exc} (the override was not applied: {name} keeps its '
                                  'default until set)')
            self._configure()
        return self._run('configure', configure)

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        result = super().on_activate(state)       # the lifecycle publishers first
        return result if result != SUCCESS else self._run('activate', self._activate)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        result = self._run('deactivate', self._deactivate)   # its last message goes out
        return result if result != SUCCESS else super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        return self._run('cleanup', self._release)

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        def shutdown() -> None:
            if state.label == 'active':        # as deactivate would: its last message
                self._deactivate()
            self._release()
        return self._run('shutdown', shutdown)

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        return self._run('error processing', self._release)

    def _run(self, name: str, hook: Callable[[], None]) -> TransitionCallbackReturn:
        """One transition's hook: SUCCESS, FAILURE on a ConfigError (released, reason kept
        and logged), ERROR on anything else (logged with its traceback)."""
        self.transition_error = ''
        try:
            hook()
        except ConfigError as exc:
            self.transition_error = ' '.join(str(exc).split())
            self._release()
            if not self._autostarting:        # at start-up it is the process's error line
                self.get_logger().error(f'{name} failed: {self.transition_error}')
            return FAILURE
        except Exception as exc:  # noqa: BLE001 - the lifecycle's ERROR, with the reason
            self.transition_error = f'{type(exc).__name__}: {exc}'
            self.get_logger().error(f'{name} failed: {self.transition_error}\n'
                                    f'{traceback.format_exc()}')
            return ERROR
        return SUCCESS

    def _forget_refused(self, parameters: list[Parameter]) -> None:
        for parameter in parameters:
            self._refused.pop(parameter.name, None)
