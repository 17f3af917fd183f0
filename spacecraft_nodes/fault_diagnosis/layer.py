"""Declaration of the fault-diagnosis layer (read by :mod:`spacecraft_nodes.layers`).

Sensor faults injected by the plant, the unknown-input observer and the residual detector;
contract in ``msg_schemas/fault_diagnosis.yaml``.
"""
from __future__ import annotations

from spacecraft_nodes.fault_diagnosis import analysis, cli
from spacecraft_nodes.fault_diagnosis import scenario as sc
from spacecraft_nodes.layers import CommandKind, Layer, Sweep

__all__ = ['LAYER']


def _plant_hook(host):
    from spacecraft_nodes.fault_diagnosis.hooks import PlantFaults

    return PlantFaults(host)


LAYER = Layer(
    name='fault_diagnosis',
    sections={
        'faults': (list[sc.ScheduledFault], []),
        'uio': (sc.UioSpec, sc.UioSpec()),
        'detector': (sc.DetectorSpec, sc.DetectorSpec()),
    },
    check=sc.check_fault_layer,
    role_parameters={'plant': sc.plant_parameters, 'uio': sc.uio_parameters,
                     'detector': sc.detector_parameters},
    hooks={'plant': _plant_hook},
    command_kinds={'fault': CommandKind(
        'plant', sc.FaultSpec,
        'sensor fault on the plant: type bias|drift|stuck|noise|intermittent, sensor (1-based '
        'number or name), magnitude in the channel unit (bias_deg_s, bias_deg, ...); '
        'start/change act from the tick relayed, stop ends it')},
    analysis=(('fault_diagnosis', analysis.fault_diagnosis_section),),
    text=analysis.fault_diagnosis_text,
    figures=analysis.fault_diagnosis_figures,
    sweeps={'inertia': Sweep(cli.inertia, 'true inertia (1+delta) I_nom, delta -60..+60 %: '
                             'stability, settling, worst fault-free UIO residual vs mu')},
)
