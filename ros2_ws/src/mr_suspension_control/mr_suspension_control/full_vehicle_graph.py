# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The full-vehicle graph in one process (composed): plant, four corners or the modal law.

``run_full_vehicle_in_process(law=...)`` builds, in one context and one EventsExecutor,
the :class:`~mr_damper_plant.full_vehicle_node.FullVehicleNode` and either

* a per-corner law (``passive``, ``skyhook``, ``fuzzy``, ``band_skyhook``, ...): one
  unchanged controller node per corner under ``/<corner>`` (and an inverse node per corner
  for a force law), or
* ``modal_skyhook``: the central :class:`ModalControllerNode` and an inverse node per
  corner under ``/<corner>``,

runs it to the end and returns the plant's report. ``python -m
mr_suspension_control.full_vehicle_graph --law modal_skyhook --mode lockstep`` runs one.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from typing import Any

__all__ = ['run_full_vehicle_in_process', 'main']


def _params(values: dict[str, Any]) -> list[Any]:
    from rclpy.parameter import Parameter
    return [Parameter(k, value=v) for k, v in values.items()]


def run_full_vehicle_in_process(law: str = 'passive', mode: str = 'lockstep',
                                duration_s: float = 1.0, road: str = 'iso8608_C',
                                seed: int = 0, speed_m_per_s: float = 20.0,
                                rate_hz: float = 1000.0, gains: dict[str, float] | None = None,
                                inverse_factory: Any = None, timeout_s: float = 120.0,
                                plant_extra: dict[str, Any] | None = None) -> dict[str, Any]:
    """
    Run the composed full-vehicle graph once; the plant's final report (a dict).

    ``inverse_factory()`` makes one inverse model per corner (default: the inverse node
    loads the shipped weights). ``gains`` are the law's gains (registry names).
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor

    from mr_damper_plant.full_vehicle import CORNERS
    from mr_damper_plant.full_vehicle_node import FullVehicleNode
    from mr_inverse_model.inverse_node import InverseNode

    from .controller_node import ControllerNode
    from .laws import get_law
    from .modal_controller_node import ModalControllerNode

    entry = get_law(law)
    gains = dict(gains or {})
    context = Context()
    kwargs = {}
    if os.environ.get('ROS_DOMAIN_ID'):
        kwargs['domain_id'] = int(os.environ['ROS_DOMAIN_ID'])
    rclpy.init(context=context, **kwargs)
    nodes: list[Any] = []
    executor = None
    try:
        if entry.scope == 'vehicle':
            nodes.append(ModalControllerNode(context=context, parameter_overrides=_params(
                {entry.parameter_name(g): float(v) for g, v in gains.items()})))
        else:
            for corner in CORNERS:
                values = {'law': entry.name, **{entry.parameter_name(g): float(v)
                                                for g, v in gains.items()}}
                nodes.append(ControllerNode(context=context, namespace=corner,
                                            parameter_overrides=_params(values)))
        if entry.force:
            for corner in CORNERS:
                extra = {} if inverse_factory is None else {'inverse': inverse_factory()}
                nodes.append(InverseNode(context=context, namespace=corner, **extra))
        plant = FullVehicleNode(context=context, parameter_overrides=_params({
            'mode': mode, 'duration_s': float(duration_s), 'road': road, 'seed': int(seed),
            'speed_m_per_s': float(speed_m_per_s), 'loop_rate_hz': float(rate_hz),
            'settle_s': 0.3, **(plant_extra or {})}))
        nodes.append(plant)
        executor = EventsExecutor(context=context)
        for node in nodes:
            executor.add_node(node)
        deadline = time.monotonic() + timeout_s
        while not plant.done.done():
            if time.monotonic() > deadline:
                raise TimeoutError('timed out waiting for the full-vehicle plant to finish')
            executor.spin_until_future_complete(plant.done, timeout_sec=0.2)
        plant.finish()
        report = plant.report()
        report['wall_s'] = time.monotonic() - deadline + timeout_s
        report['state'] = plant.car.state[:, 0].tolist()
        return report
    finally:
        for node in nodes:
            node.destroy_node()
        if executor is not None:
            executor.shutdown()
        rclpy.try_shutdown(context=context)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='full_vehicle_graph', description=__doc__)
    parser.add_argument('--law', default='passive')
    parser.add_argument('--mode', choices=('lockstep', 'realtime'), default='lockstep')
    parser.add_argument('--duration', type=float, default=2.0)
    parser.add_argument('--road', default='iso8608_C')
    parser.add_argument('--seed', type=int, default=0)
    args = parser.parse_args(argv)
    try:
        report = run_full_vehicle_in_process(args.law, args.mode, args.duration, args.road,
                                             args.seed)
    except (ValueError, TimeoutError) as exc:
        print(f'full_vehicle_graph: error: {exc}', file=sys.stderr)
        return 2
    report.pop('state')
    print(json.dumps({k: v for k, v in report.items() if '.' not in k}, indent=1))
    return 0


if __name__ == '__main__':
    sys.exit(main())
