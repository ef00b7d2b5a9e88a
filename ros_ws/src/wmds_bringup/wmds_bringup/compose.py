"""Compose several wmds nodes in one process on one executor (``wmds launch --single-process``).

Usage: ``python -m wmds_bringup.compose --node NAME=MODULE [...] [--end-with NAME] --ros-args ...``
where MODULE is a node module exposing ``NODE_CLASS``.
"""

from __future__ import annotations

import argparse
import importlib
import sys

__all__ = ['main']


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ros_args = argv[argv.index('--ros-args'):] if '--ros-args' in argv else []
    own_args = argv[:len(argv) - len(ros_args)]
    parser = argparse.ArgumentParser(prog='wmds_bringup.compose')
    parser.add_argument('--node', action='append', required=True, metavar='NAME=MODULE')
    parser.add_argument('--end-with', action='append', default=[], metavar='NAME')
    args = parser.parse_args(own_args)

    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from wmds_sim.core.schema import ConfigError
    from wmds_sim.ros_adapter.runner import TEARDOWN_LIMIT_S, process_stop_request, spin_nodes

    stop = process_stop_request()
    rclpy.init(args=['wmds_compose', *ros_args], signal_handler_options=SignalHandlerOptions.NO)
    nodes = {}
    try:
        for item in args.node:
            name, _, module = item.partition('=')
            nodes[name] = importlib.import_module(module).NODE_CLASS(node_name=name)
    except ConfigError as err:
        print(f'ERROR: invalid configuration: {err}', file=sys.stderr)
        for node in nodes.values():
            node.destroy_node()
        rclpy.try_shutdown()
        return 2
    return spin_nodes(list(nodes.values()),
                      end_with=[nodes[name] for name in args.end_with if name in nodes],
                      stop=stop, teardown_limit_s=TEARDOWN_LIMIT_S)


if __name__ == '__main__':
    sys.exit(main())
