"""Declaration of the secure-state-estimation layer (read by :mod:`spacecraft_nodes.layers`).

Sensor attacks injected by the network and the secure state estimator; contract in
``msg_schemas/secure_estimation.yaml``.
"""
from __future__ import annotations

from spacecraft_nodes.layers import CommandKind, Layer, Sweep
from spacecraft_nodes.secure_estimation import analysis, cli
from spacecraft_nodes.secure_estimation import scenario as sc

__all__ = ['LAYER']


def _network_hook(host):
    from spacecraft_nodes.secure_estimation.hooks import NetworkSensorAttacks

    return NetworkSensorAttacks(host)


LAYER = Layer(
    name='secure_estimation',
    sections={
        'secure_estimator': (sc.SecureEstimatorSpec, sc.SecureEstimatorSpec()),
        'sensor_attacks': (list[sc.ScheduledSensorAttack], []),
    },
    check=sc.check_scenario,
    role_parameters={'network': sc.network_attack_parameters,
                     'secure_estimator': sc.secure_estimator_parameters},
    hooks={'network': _network_hook},
    command_kinds={'sensor_attack': CommandKind(
        'network', sc.SensorAttackSpec,
        'additive sensor attack on the uplink: type bias|ramp|sinusoid, sensor (1-based number '
        'or name), bias_deg|bias_deg_s, slope_deg_per_s|slope_deg_s_per_s, amplitude_deg|'
        'amplitude_deg_s + frequency_hz; start/change act from the tick relayed, stop ends it')},
    analysis=(('secure_estimation', analysis.secure_estimation_metrics),),
    text=analysis.secure_estimation_text,
    figures=analysis.secure_estimation_figures,
    sweeps={'sse-bias': Sweep(cli.cmd_sweep_sse_bias, 'deterministic sensor-bias sweep of the '
                              'secure state estimator (six, nine, compact)')},
    register_cli=cli.register,
)
