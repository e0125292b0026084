"""``tdc bag record|play|info|recover``: rosbag2-compatible MCAP bags without rosbag2."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from tdc_control.commands.summaries import SUMMARIES


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        'bag', help=SUMMARIES['bag'])
    sub = parser.add_subparsers(dest='bag_command', required=True, metavar='ACTION')

    rec = sub.add_parser('record', help='record topics to a new bag directory (stop with '
                         'Ctrl-C or SIGTERM: the bag is finished cleanly)')
    rec.add_argument('-o', '--output', required=True, metavar='DIR',
                     help='bag directory to create (must not exist or be empty)')
    rec.add_argument('topics', nargs='*', metavar='TOPIC',
                     help='topics to record (relative names are expanded and remapped as '
                     'rosbag2 does: node namespace, ~, remapping rules)')
    rec.add_argument('-a', '--all', action='store_true', help='record every topic')
    rec.add_argument('-e', '--regex', metavar='R', help='also record topics matching R')
    rec.add_argument('-x', '--exclude', metavar='R', help='skip topics matching R')
    rec.add_argument('--max-duration', type=float, default=0.0, metavar='S',
                     help='split files after S seconds (0: never)')
    rec.add_argument('-b', '--max-size', type=int, default=0, metavar='BYTES',
                     help='split files at BYTES (0: never)')
    rec.add_argument('--compression', choices=('zstd', 'none'), default='zstd',
                     help='MCAP chunk compression (default zstd)')
    rec.add_argument('--flush-interval', type=float, default=1.0, metavar='S',
                     help='write and fsync buffered data every S seconds (default 1); '
                     'a crash loses at most that much')
    rec.add_argument('--ros-args', nargs=argparse.REMAINDER, default=[], dest='ros_args',
                     metavar='ARG', help='ROS arguments of the recorder node, e.g. '
                     '-r __ns:=/robot -r joint_states:=/arm/joint_states (must come last)')
    rec.set_defaults(func=run_record)

    play = sub.add_parser('play', help='publish a bag with its recorded timing')
    play.add_argument('bag', metavar='BAG', help='bag directory or a single .mcap/.db3 file')
    play.add_argument('-r', '--rate', type=float, default=1.0, help='speed factor (default 1)')
    play.add_argument('-l', '--loop', action='store_true', help='repeat until stopped')
    play.add_argument('--start-offset', type=float, default=0.0, metavar='S',
                      help='skip the first S seconds of the bag')
    play.add_argument('--topics', nargs='+', default=[], metavar='TOPIC',
                      help='play only these topics')
    play.add_argument('--remap', action='append', default=[], metavar='FROM:=TO',
                      help='publish topic FROM as TO')
    play.add_argument('--clock', nargs='?', type=float, const=40.0, default=0.0, metavar='HZ',
                      help='publish /clock with the bag time at HZ (default 40)')
    play.add_argument('-p', '--start-paused', action='store_true',
                      help='wait for SIGUSR1 before playing (SIGUSR1 toggles pause)')
    play.add_argument('-d', '--delay', type=float, default=None, metavar='S',
                      help='wait S seconds after creating the publishers, 0: publish at once '
                      '(default: until discovery has matched the subscribers already running '
                      '- their count unchanged for 0.25 s - at most 4 s)')
    play.add_argument('--wait-for-subscribers', type=int, default=0, metavar='N',
                      help='start only when every topic has N matched subscriptions (a '
                      'volatile subscriber misses what is sent before the match; max 30 s)')
    play.set_defaults(func=run_play)

    info = sub.add_parser('info', help='print what a bag holds (as ros2 bag info)')
    info.add_argument('bag', metavar='BAG', help='bag directory or a single .mcap/.db3 file')
    info.set_defaults(func=run_info)

    recover = sub.add_parser('recover', help='salvage a damaged bag (killed recording, lost '
                             'metadata.yaml, corrupt chunks); originals are kept as *.orig')
    recover.add_argument('bag', metavar='DIR')
    recover.set_defaults(func=run_recover)

    from tdc_control.commands import bag_stats
    bag_stats.register(sub)


def run_record(args: argparse.Namespace) -> int:
    from tdc_control.bag.recorder import Selection, record
    from tdc_control.bag.writer import check_new_directory
    selection = Selection(args.topics, args.all, args.regex, args.exclude)
    check_new_directory(args.output)

    def announce(text: str) -> None:
        print(text, flush=True)

    metadata, report = record(args.output, selection, args.compression, args.max_size,
                              args.max_duration, args.flush_interval, announce=announce,
                              ros_args=args.ros_args)
    lost_any = False
    for topic, entry in report.items():
        lost = entry['lost']
        lost_any = lost_any or bool(lost)
        print(f'{topic}: {entry["received"]} messages, lost '
              f'{"unknown (several publishers)" if lost is None else lost}', flush=True)
    print(f'wrote {args.output}: {metadata.message_count} messages in '
          f'{len(metadata.files)} file(s)', flush=True)
    if lost_any:
        print('tdc bag record: warning: messages were lost (gaps in publication sequence '
              'numbers)', file=sys.stderr)
    return 0


def run_play(args: argparse.Namespace) -> int:
    from tdc_control.bag.player import PlayOptions, parse_remaps, play
    options = PlayOptions(args.rate, args.loop, args.start_offset, args.topics,
                          parse_remaps(args.remap), args.clock, args.start_paused, args.delay,
                          args.wait_for_subscribers)
    count = play(args.bag, options, announce=lambda text: print(text, flush=True))
    print(f'published {count} messages', flush=True)
    return 0


def run_info(args: argparse.Namespace) -> int:
    from tdc_control.bag.info import bag_info
    print(bag_info(args.bag))
    return 0


def run_recover(args: argparse.Namespace) -> int:
    from tdc_control.bag.recover import recover
    metadata, notes = recover(args.bag)
    for note in notes:
        print(note)
    print(f'{args.bag}: {metadata.message_count} messages in {len(metadata.files)} file(s)')
    return 0
