"""``tdc view``: the live loop on a local Foxglove WebSocket server (the Foxglove app connects).

Bridges ``/joint_states``, ``/effort_commands``, ``/tdc_controller/controller_state`` (its
fields named) and ``/diagnostics`` (see :mod:`tdc_control.view`) onto
``ws://HOST:PORT`` with Foxglove's SDK, until SIGINT/SIGTERM. Bound to 127.0.0.1 unless
``--host`` says otherwise: the server has no authentication. ``--layout FILE`` writes the
Foxglove layout for ``--joints`` instead (``config/foxglove/tdc.json`` is the one for
``joint1``). ``tdc demo --view`` runs this beside the demo (:func:`view_beside`).
"""

from __future__ import annotations

import argparse
import signal
import subprocess
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from tdc_control.commands.summaries import SUMMARIES
from tdc_control.optional import FOXGLOVE, require
from tdc_control.params import ConfigError
from tdc_control.params_files import write_text_file

DEFAULT_PORT = 8765
DEFAULT_HOST = '127.0.0.1'
READY = 'tdc view: Foxglove WebSocket server on '


def add_server_arguments(parser: argparse.ArgumentParser, prefix: str = '') -> None:
    """``--[prefix]port`` and ``--[prefix]host`` (``tdc view`` and ``tdc demo --view``)."""
    parser.add_argument(f'--{prefix}port', type=int, default=DEFAULT_PORT, metavar='PORT',
                        help=f'WebSocket port of the view (default {DEFAULT_PORT}; 0: any free)')
    parser.add_argument(f'--{prefix}host', default=DEFAULT_HOST, metavar='ADDRESS',
                        help=f'address the view binds to (default {DEFAULT_HOST}: this '
                        'machine only; 0.0.0.0 for every interface)')


def add_demo_arguments(parser: argparse.ArgumentParser) -> None:
    """``tdc demo --view [--view-port P] [--view-host A]``."""
    parser.add_argument('--view', action='store_true',
                        help='run the live view (tdc view) beside the demo')
    add_server_arguments(parser, 'view-')


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        'view', help=SUMMARIES['view'])
    add_server_arguments(parser)
    parser.add_argument('--layout', default=None, metavar='FILE.json',
                        help='write the Foxglove layout for --joints to FILE and exit')
    parser.add_argument('--joints', default='joint1', metavar='NAME[,NAME...]',
                        help='joint names of the layout (default joint1)')
    parser.add_argument('--namespace', default=None, metavar='NS',
                        help='view the loop whose nodes run in namespace NS (as -r __ns:=NS)')
    parser.add_argument('--ros-args', nargs=argparse.REMAINDER, default=[], dest='ros_args',
                        metavar='ARG', help='ROS arguments of the view node, as the nodes '
                        'take them: -r __ns:=/robot -r joint_states:=/arm/joint_states '
                        '(must come last)')
    parser.set_defaults(func=run)


def view_ros_args(namespace: str | None, ros_args: list[str]) -> list[str]:
    """The view node's ROS arguments: ``--namespace`` as ``-r __ns:=NS`` before the rest."""
    if namespace is None:
        return list(ros_args)
    if not namespace.startswith('/'):
        namespace = '/' + namespace
    return ['-r', f'__ns:={namespace}', *ros_args]


def check_port(port: int, name: str = '--port') -> int:
    if not 0 <= port <= 65535:
        raise ConfigError(f'{name}: {port} is not a TCP port (expected 0..65535)')
    return port


def run(args: argparse.Namespace) -> int:
    from tdc_control.view.layout import dumps, layout
    if args.layout is not None:
        joints = [name.strip() for name in args.joints.split(',') if name.strip()]
        write_text_file(args.layout, dumps(layout(joints)), 'layout')
        print(f'tdc view: layout for {", ".join(joints)} written to {args.layout}')
        return 0
    serve(args.host, check_port(args.port), view_ros_args(args.namespace, args.ros_args))
    return 0


def serve(host: str, port: int, ros_args: list[str] | None = None) -> None:
    """Run the bridge until SIGINT/SIGTERM; ``ros_args``: the node's (after ``--ros-args``:
    namespace, remapping rules), so that its topics resolve as the loop's nodes' do."""
    foxglove = require(FOXGLOVE)
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    from tdc_control.view.bridge import ViewBridge

    stopping = {'now': False}

    def on_signal(signum: int, frame: Any) -> None:
        stopping['now'] = True

    previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    context = foxglove.Context()
    try:
        server = foxglove.start_server(name='tdc_control', host=host, port=port,
                                       context=context)
    except RuntimeError as exc:
        raise OSError(f'--host/--port: cannot serve on {host}:{port} ({exc})') from None
    try:
        rclpy.init(args=['tdc_view', '--ros-args', *ros_args] if ros_args else None,
                   signal_handler_options=SignalHandlerOptions.NO)
    except (RuntimeError, ValueError) as exc:  # rcl refuses the arguments
        server.stop()
        from tdc_control.ros.params import rcl_error_line
        raise ConfigError(f'--ros-args: {rcl_error_line(exc)}') from None
    node = None
    try:
        node = rclpy.create_node('tdc_view', start_parameter_services=False,
                                 enable_rosout=False)
        bridge = ViewBridge(node, context, announce=lambda text: print(text, flush=True))
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        print(f'{READY}ws://{host}:{server.port} (Foxglove: Open connection → Foxglove '
              'WebSocket; layout config/foxglove/tdc.json)', flush=True)
        while not stopping['now']:
            executor.spin_once(timeout_sec=0.1)
        executor.remove_node(node)
        counts = ', '.join(f'{topic} {count}' for topic, count in bridge.received.items())
        print(f'tdc view: stopped; messages received: {counts}', flush=True)
    finally:
        server.stop()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)


@contextmanager
def view_beside(enabled: bool, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT,
                timeout_s: float = 30.0) -> Iterator[dict[str, str] | None]:
    """``tdc view`` as a process on a private domain (yielded, for the run to use) while the
    block runs; yields None (no view, the run picks its own domain) unless ``enabled``."""
    if not enabled:
        yield None
        return


    from tdc_control.ros.processes import executable, private_domain, wait_for_line
    check_port(port, '--view-port')
    with private_domain() as env:
        process = subprocess.Popen([executable('tdc'), 'view', '--host', host,
                                    '--port', str(port)], env=env, stdout=subprocess.PIPE,
                                   stderr=subprocess.STDOUT, text=True)
        try:
            assert process.stdout is not None
            seen: list[str] = []
            try:
                line = wait_for_line(process.stdout, lambda text: text.startswith(READY),
                                     timeout_s, seen)
            except RuntimeError:
                raise OSError(f'--view: tdc view exited ({process.wait()}) before serving: '
                              + ' / '.join(seen[-3:])) from None
            except TimeoutError:
                raise OSError(f'--view: tdc view not serving within {timeout_s:g} s') from None
            print(line.rstrip(), flush=True)
            # Keep reading its output so that a full pipe never stalls it.
            threading.Thread(target=process.stdout.read, daemon=True).start()
            yield env
        finally:
            if process.poll() is None:
                process.send_signal(signal.SIGINT)
                try:
                    process.wait(5.0)
                except subprocess.TimeoutExpired:
                    process.kill()
                    process.wait(5.0)

