# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The cost of real sensing: the laws on true states against states estimated from sensors.

``python benchmarks/bench_bridge.py [--seeds 5] [--duration 10] [--out results/bridge]
[--damper FILE [--weights W] [--gains G] | --damper-profile DIR]``

For passive, skyhook, fuzzy (the GWO gains of the tuned profile) and the project's own law
(band_skyhook) on the calibrated class C road (profile ``paper_calibrated``), over the same
road and sensor seeds, offline:

* **true states**: the law reads the plant's true body velocity, stroke and stroke rate
  (what ``plant_node`` publishes), its command goes to the virtual ECU in whole mA;
* **estimated states**: the law reads what the bridge estimates from the virtual sensors
  (12-bit accelerometers and stroke sensor with noise and bias, CAN frames with CRC and
  counter, :class:`mr_damper_bridge.estimator.CornerEstimator`), the same loop the bridge
  runs in the graph (``mr_damper_bridge.offline.run_sensing_loop``; the graph in lockstep
  equals it, ``test_graph_bridge.py``).

The ride figures are those of the true plant. Reported per law: RMS body acceleration,
deflection and tyre load, the change against passive in both cases, the fraction of the
body-acceleration reduction kept with estimated states, and the estimator's RMS errors
(body velocity, stroke rate, damper force, tyre load) against the plain alternative
(integration with a high-pass, the best of three cut-offs). Writes ``OUT/sensing.json``.

``--damper FILE`` runs it for that damper file (either family: the ECU simulates it, the
estimator models its force) with the inverse of ``--weights`` and the gains of ``--gains``
(``--profile`` names the gains profile); ``--damper-profile DIR`` takes damper, inverse,
gains and gains profile from a damper profile folder (``calibrate_damper --out DIR``),
verified by SHA-256. Give such a run an ``--out`` of its own.
"""
import argparse
import json
from pathlib import Path
import time

import numpy as np

LAWS = ('passive', 'skyhook', 'fuzzy', 'band_skyhook')


def _rms(x):
    x = np.asarray(x, dtype=float)
    return float(np.sqrt(np.mean(x * x)))


def _policy(law, damper, defaults, inverse, ratio):
    from mr_suspension_control.laws.registry import get_law, make_controller
    entry = get_law(law)
    gains = {g.name: defaults.gain(law, g.name) for g in entry.gains}
    controller = make_controller(law, damper, installation_ratio=ratio, **gains)
    controller.reset()
    if inverse is not None:
        inverse.reset()
    i_max = damper.current_max_A

    def policy(v, s, r):
        out = controller.compute_one(v, s, r)
        if not entry.force:
            return out
        return min(max(inverse.predict_one(s, r, out), 0.0), i_max)

    return policy, gains


def _high_pass_errors(truth, ratio, codec, sensor_seed, settle):
    """RMS errors of integration with a high-pass at each of three cut-offs (Hz)."""
    from mr_damper_bridge.estimator import HighPassIntegrator
    from mr_damper_bridge.sensors import CornerSensors
    out = {}
    for cutoff in (0.1, 0.3, 1.0):
        hp = HighPassIntegrator(ratio, 1e-3, cutoff)
        sensors = CornerSensors(codec.sensor_scale, sensor_seed)
        est = np.array([hp.update(*codec.physical(sensors.sample(values))[:2]) for values in
                        zip(truth['body_acceleration'], truth['wheel_acceleration'],
                            truth['stroke'])])
        out[str(cutoff)] = {
            'body_velocity': _rms(est[settle:, 0] - truth['body_velocity'][settle:]),
            'stroke_rate': _rms(est[settle:, 1] - truth['stroke_rate'][settle:])}
    return out


def _graph_damper(args):
    """Return run_graph's options for the damper, inverse and gains of this run."""
    if args.damper_profile is not None:
        return ['--profile', str(args.damper_profile), '--gains-profile', args.profile]
    return ['--gains-profile', args.profile, *(
        a for flag, value in (('--damper', args.damper), ('--weights', args.weights),
                              ('--gains', args.gains)) if value for a in (flag, value))]


def _graph(args, out_dir):
    """Run the graph through the bridge (lockstep and realtime) for seed 0 and compare."""
    import subprocess
    import sys
    results = {}
    rt = ['--realtime-priority', '50', '--lock-memory', '--cpu-dma-latency-us', '0']
    # The composed cases put controller and inverse in one mrsus_container process (one DDS
    # hop less a sample), then the bridge with them too (no DDS hop on the loop's path: the
    # ECU's pseudo-terminal is the only link between processes).
    composed = ['--compose', 'controller_node,inverse_node']
    composed_bridge = ['--compose', 'bridge_node,controller_node,inverse_node']
    for case, mode, extra in (('lockstep', 'lockstep', []),
                              ('realtime', 'realtime', ['--rate', '1000']),
                              ('realtime_rt', 'realtime', ['--rate', '1000', *rt]),
                              ('realtime_rt_composed', 'realtime',
                               ['--rate', '1000', *rt, *composed]),
                              ('realtime_rt_composed_bridge', 'realtime',
                               ['--rate', '1000', *rt, *composed_bridge])):
        folder = out_dir / f'graph_{case}'
        cmd = [sys.executable, '-m', 'mr_suspension_control.graph.run_graph', '--plant', 'bridge',
               '--mode', mode, '--laws', ','.join(LAWS), '--duration', repr(args.duration),
               *_graph_damper(args), '--seed', '0', '--sensor-seed', '1000',
               '--out', str(folder), '--force', *extra]  # refreshes its own results
        print(' '.join(cmd[1:]), flush=True)
        done = subprocess.run(cmd, stderr=subprocess.PIPE, text=True)
        sys.stderr.write(done.stderr)
        if done.returncode != 0 and case == 'lockstep':
            raise SystemExit(f'bench_bridge: the lockstep graph failed:\n{done.stderr[-2000:]}')
        if done.returncode != 0:
            # Realtime with SCHED_FIFO on a loaded machine can starve the recorder (normal
            # priority, off the loop's path) until it loses messages; run_graph then fails
            # the run. Kept as a figure of this machine, not an abort.
            lines = [line for line in done.stderr.splitlines() if line.strip()]
            results[case] = {'failed': lines[-1] if lines else f'exit {done.returncode}'}
            continue
        results[case] = json.loads((folder / 'summary.json').read_text())
    return results


def _damper_inputs(args, parser):
    """Resolve --damper / --damper-profile into args; return the damper (one-line errors)."""
    from mr_damper_plant.params import load_damper, ParameterError
    from mr_damper_plant.spencer import damper_for
    if args.damper_profile is not None:
        from mr_common.damper_profile import profile_into_args
        if args.damper or args.weights or args.gains or args.profile:
            parser.error('--damper-profile gives the damper, the weights, the gains and the '
                         'gains profile: drop --damper, --weights, --gains and --profile')
        args.profile = profile_into_args(args, parser, '--damper-profile').gains_profile
    args.profile = args.profile or 'paper_calibrated'
    try:
        return damper_for(load_damper(args.damper))
    except ParameterError as exc:
        parser.error(f'--damper: {" ".join(str(exc).split())}')


def main(argv=None):
    """Run the offline comparison (and with ``--graph`` the graph), write the JSON."""
    parser = argparse.ArgumentParser(prog='bench_bridge', description=__doc__.split('\n')[1])
    parser.add_argument('--seeds', type=int, default=5)
    parser.add_argument('--duration', type=float, default=10.0)
    parser.add_argument('--profile', default=None,
                        help='gains profile (default: paper_calibrated; with --damper-profile '
                        "the folder's)")
    parser.add_argument('--damper', default=None, metavar='FILE',
                        help="damper file, either family (default: the paper's)")
    parser.add_argument('--weights', default=None, help='inverse weights (default: shipped)')
    parser.add_argument('--gains', default=None, metavar='FILE',
                        help='gains file (default: the shipped tuned gains)')
    parser.add_argument('--damper-profile', default=None, metavar='DIR',
                        help='damper profile folder: its damper, inverse, gains and gains '
                        'profile (not with --damper, --weights, --gains or --profile)')
    parser.add_argument('--out', type=Path, default=Path('results/bridge'))
    parser.add_argument('--graph', action='store_true',
                        help='also run_graph --plant bridge, lockstep and realtime at 1 kHz '
                        '(realtime options off, then SCHED_FIFO 50 + mlockall + '
                        'cpu_dma_latency 0, then so with controller and inverse in one '
                        'mrsus_container, then with the bridge in it too), seed 0 (sensor '
                        'seed 1000), and compare lockstep with the offline loop')
    args = parser.parse_args(argv)
    damper = _damper_inputs(args, parser)
    from mr_damper_bridge.codec import CanCodec
    from mr_damper_bridge.offline import run_sensing_loop
    from mr_damper_plant.params import load_quarter_car
    from mr_damper_plant.roads import make_road
    from mr_inverse_model.runtime import load_inverse
    from mr_suspension_control.laws.gains import tuned_defaults

    defaults = tuned_defaults(args.gains, args.profile)
    speed, ratio = defaults.speed_m_per_s, defaults.installation_ratio
    car = load_quarter_car(installation_ratio=ratio)
    codec = CanCodec()
    settle = 1000  # the first second: the filter's start-up, left out of its error figures
    seeds = list(range(args.seeds))
    t0 = time.monotonic()
    runs = {law: {'true': [], 'estimated': []} for law in LAWS}
    errors = []
    baseline = []
    seed0 = {}
    gains_used = {}
    for seed in seeds:
        road = make_road('iso8608_C', speed, args.duration, 1e-3, seed)
        sensor_seed = 1000 + seed
        for law in LAWS:
            for kind in ('true', 'estimated'):
                if law == 'passive' and kind == 'estimated':
                    runs[law][kind].append(runs[law]['true'][-1])  # reads no state
                    continue
                inverse = (load_inverse(args.weights) if law in ('fuzzy', 'band_skyhook')
                           else None)
                policy, gains_used[law] = _policy(law, damper, defaults, inverse, ratio)
                res = run_sensing_loop(policy, road, car, damper, 1e-3, sensor_seed, speed,
                                       use_estimates=kind == 'estimated', codec=codec)
                tr, est = res.truth, res.estimate
                runs[law][kind].append({'rms_body_accel': _rms(tr['body_acceleration']),
                                        'rms_deflection': _rms(tr['deflection']),
                                        'rms_tire_load': _rms(tr['tire_load'])})
                if seed == 0 and kind == 'estimated':
                    seed0[law] = runs[law][kind][-1]
                if kind == 'estimated':
                    errors.append({k: _rms(est[k][settle:] - tr[k][settle:]) for k in (
                        'body_velocity', 'stroke_rate', 'damper_force', 'tire_load')}
                        | {'law': law, 'seed': seed})
            if law == 'skyhook':
                baseline.append(_high_pass_errors(tr, ratio, codec, sensor_seed, settle))
        print(f'seed {seed} done, {time.monotonic() - t0:.0f} s', flush=True)
    table = {}
    for law in LAWS:
        entry = {'gains': gains_used.get(law, {})}
        for kind in ('true', 'estimated'):
            per = runs[law][kind]
            entry[kind] = {k: float(np.mean([p[k] for p in per])) for k in per[0]}
            entry[kind]['change_vs_passive_percent'] = {
                k: float(np.mean([100.0 * (p[k] / q[k] - 1.0) for p, q in
                                  zip(per, runs['passive']['true'])])) for k in per[0]}
        red_true = -entry['true']['change_vs_passive_percent']['rms_body_accel']
        red_est = -entry['estimated']['change_vs_passive_percent']['rms_body_accel']
        entry['body_accel_reduction_kept'] = (red_est / red_true if law != 'passive'
                                              and red_true != 0 else None)
        table[law] = entry
    from mr_common.provenance import file_sha256
    out = {'profile': args.profile, 'damper': {
               'file': args.damper, 'model': damper.params.model,
               'sha256': file_sha256(args.damper) if args.damper else None},
           'damper_profile': args.damper_profile, 'weights': args.weights,
           'gains_file': args.gains, 'speed_m_per_s': speed, 'installation_ratio': ratio,
           'road': 'iso8608_C', 'duration_s': args.duration, 'road_seeds': seeds,
           'sensor_seeds': [1000 + s for s in seeds],
           'settle_s_for_errors': settle * 1e-3, 'laws': table,
           'estimator_rms_error_mean': {k: float(np.mean([e[k] for e in errors])) for k in (
               'body_velocity', 'stroke_rate', 'damper_force', 'tire_load')},
           'estimator_rms_error_max': {k: float(np.max([e[k] for e in errors])) for k in (
               'body_velocity', 'stroke_rate', 'damper_force', 'tire_load')},
           'estimator_rms_error_runs': errors,
           'high_pass_integration_rms_error_skyhook_runs': baseline,
           'high_pass_integration_rms_error_mean': {
               cut: {k: float(np.mean([b[cut][k] for b in baseline])) for k in
                     ('body_velocity', 'stroke_rate')} for cut in baseline[0]},
           'kalman_rms_error_skyhook_runs': [{k: e[k] for k in ('body_velocity', 'stroke_rate')}
                                             for e in errors if e['law'] == 'skyhook'],
           'wall_s': time.monotonic() - t0}
    if args.graph:
        graph = _graph(args, args.out)
        lock = graph['lockstep']['laws']
        out['graph'] = {
            'lockstep_true_minus_offline_seed0': {
                law: {k: lock[law]['true'][k] - seed0.get(law, runs['passive']['true'][0])[k]
                      for k in ('rms_body_accel', 'rms_deflection', 'rms_tire_load')}
                for law in LAWS},
            'lockstep': {law: {'true': lock[law]['true'], 'bridge': lock[law]['bridge'],
                               'estimator_rms_error': lock[law]['estimator_rms_error']}
                         for law in LAWS},
            **{key: ({law: {'loop': e['loop'], 'true': e.get('true'), 'bridge': e['bridge']}
                      for law, e in graph[case]['laws'].items()} if 'laws' in graph[case]
                     else graph[case])
               for key, case in (('realtime_1khz', 'realtime'),
                                 ('realtime_1khz_rt', 'realtime_rt'),
                                 ('realtime_1khz_rt_composed_control',
                                  'realtime_rt_composed'),
                                 ('realtime_1khz_rt_composed_bridge',
                                  'realtime_rt_composed_bridge'))}}
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / 'sensing.json').write_text(json.dumps(out, indent=1) + '\n')
    print(f"{'law':14s} {'true dRMS a_b %':>16s} {'est. dRMS a_b %':>16s} {'kept':>6s}")
    for law, e in table.items():
        kept = e['body_accel_reduction_kept']
        print(f"{law:14s} {e['true']['change_vs_passive_percent']['rms_body_accel']:16.2f} "
              f"{e['estimated']['change_vs_passive_percent']['rms_body_accel']:16.2f} "
              f"{'' if kept is None else f'{100 * kept:5.1f}%':>6s}")
    print('estimator RMS error (mean over runs):', out['estimator_rms_error_mean'])
    print('high-pass integration, mean over the skyhook runs:',
          out['high_pass_integration_rms_error_mean'])
    if args.graph:
        print('graph lockstep true - offline (seed 0):',
              out['graph']['lockstep_true_minus_offline_seed0'])
    print(f'wrote {args.out / "sensing.json"} in {out["wall_s"]:.0f} s')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
