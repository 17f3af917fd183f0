"""The nonlinear-encoding layer (issue 5) inside the plant, network and controller nodes.

Each core node owns one of the classes below (created at the end of its ``__init__``, called
from a few hooks); with the layer off (the default parameters) every hook is a no-op and the node
behaves exactly as before.  The numerics are the components of
:mod:`spacecraft_nodes.encoding.core.continuous_loop`, one per node, in the per-sample order documented
there, so the graph reproduces :func:`~spacecraft_nodes.encoding.core.continuous_loop.simulate_continuous_loop`
sample for sample (tests/encoding/test_graph.py checks it bit for bit).

Time base: one lockstep tick is one link period ``T = sample_time_s`` (1 ms for the 1 kHz link).

* :class:`PlantEncoding` -- the continuous-time plant: with ``continuous_time`` (and the
  ``linear`` model) the plant integrates ``x' = A_c x + B_c u`` with RK4 at ``T / substeps``
  (:class:`~spacecraft_nodes.encoding.core.continuous_loop.AttitudePlant`) instead of the exact ZOH map.
  Both are exact for the double integrator under a held torque (its solution is a quadratic in
  ``t``), so they agree to rounding; RK4 is chosen because the controller's observer integrates
  the *same* RK4 map, so ``x_hat = x`` is an exact fixed point and the un-attacked residual sits
  at the float64 floor (with the ZOH map it would sit at rounding level, ~1e-17, instead).  The
  master Chua circuit advances with the plant and ``xi(t_k)`` is published on
  ``/plant/chua_sync`` right after the sample.  The decoder divides each received command by
  ``1 + eps xi`` using the ``xi`` *of the command's stamp* (kept per stamp), so a delayed command
  is decoded with the factor it was encoded with.
* :class:`NetworkEncoding` -- the sync scalar crosses the link like any other message: its own
  :class:`~spacecraft_nodes.core.link.LinkDirection` with the uplink's parameters (live changes
  included) and its own random stream.  The Lemma-1 attacker is latched once per slot ``k``
  (``u_a,k``, ``y_a,k``; its copy is advanced lazily when slot ``k + 1`` opens), adds ``y_a,k`` to
  the plant sample ``k`` and ``u_a,k`` to the torque command that enters the link in slot ``k``,
  and publishes its ground truth on ``/network/stealthy_attack``.
* :class:`ControllerEncoding` -- the continuous-time controller mode: the measurement and the
  sync scalar of one sample arrive on different topics in no guaranteed order, so they are paired
  by ``header.stamp``; sample ``k`` is used once both parts are in (only the measurement without
  the circuits).  The observer and the slave are advanced over the periods since the last used
  sample (held innovation over the first, zero innovation over any further, skipped ones), then
  sampled: ``nu = y - C x_hat``, ``u = -K x_hat``, slave innovation latched, ``u_tx = (1 + eps
  xi_hat) u``.  The command is stamped with the sample's stamp.  A sample older than the last one
  used is ignored; an incomplete sample is dropped once a later one completes.
"""
from __future__ import annotations

from collections import OrderedDict

import numpy as np

from spacecraft_nodes.encoding.core.chua import ChuaMaster, ChuaParameters, ChuaSlave
from spacecraft_nodes.encoding.core.continuous_loop import AttitudePlant, ObserverPD
from spacecraft_nodes.core.control import diagonal_observer_gain, pd_gains
from spacecraft_nodes.encoding.core.encoding import Decoder, Encoder, EncodingParameters
from spacecraft_nodes.core.link import LinkDirection
from spacecraft_nodes.core.model import STATE_NAMES, continuous_model
from spacecraft_nodes.core.rng import stream
from spacecraft_nodes.core.sensors import sensor_suite
from spacecraft_nodes.encoding.core.stealthy_attack import StealthyAttacker, StealthyAttackParameters
from spacecraft_nodes.graph.messages import joint_state, joint_values, stamp_ns, tick_time_ns, wrench, wrench_torque

__all__ = ['PLANT_PARAMETERS', 'NETWORK_PARAMETERS', 'CONTROLLER_PARAMETERS', 'ContinuousPlant',
           'PlantEncoding', 'NetworkEncoding', 'ControllerEncoding']

_CHUA = {
    'chua_enabled': False,
    'chua_alpha': 15.6,
    'chua_beta': 28.0,
    'chua_m0': -8.0 / 7.0,
    'chua_m1': -5.0 / 7.0,
    'chua_bp': 1.0,
    'chua_time_scale': 50.0,
    'chua_substeps': 4,
}
_ENCODING = {
    'encoding_enabled': False,
    'encoding_eps': 0.15,
    'encoding_guard': 0.5,
    'encoding_xi_bound': 2.3,
    'encoding_allow_clipping_on_attractor': False,
    'encoding_start_s': 2.0,
}
PLANT_PARAMETERS = {
    'continuous_time': False,
    'continuous_substeps': 4,
    **_CHUA,
    # core.chua.attractor_state() of the default parameters (the orchestrator passes the one of
    # the scenario's parameters, or the scenario's own initial state)
    'chua_master_initial_state': [0.7066421751857339, 0.10477500532338185, -1.5406055629535413],
    **_ENCODING,
}
NETWORK_PARAMETERS = {
    'stealthy_attack_enabled': False,
    'stealthy_attack_start_s': 40.0,
    'stealthy_attack_r_a_n_m': 1.0,
    'stealthy_attack_target_axis': 'pitch',
    'stealthy_attack_model_inertia_kg_m2': [10.0, 12.0, 2.0],
    'stealthy_attack_natural_frequency_rad_s': 0.1,
    'stealthy_attack_damping_ratio': 0.8,
    'stealthy_attack_sensors': 'six',
}
CONTROLLER_PARAMETERS = {
    'sample_time_s': 0.1,
    'observer_enabled': False,
    'observer_poles_rad_s': [-5.0, -5.0, -5.0, -4.0, -4.0, -4.0],
    'observer_initial_state': [0.0] * 6,
    'observer_substeps': 4,
    **_CHUA,
    'chua_lc': 8.0,
    'chua_coupling': 'pecora_carroll',
    'chua_slave_initial_state': [0.0, 0.0, 0.0],
    **_ENCODING,
}
_MAX_PENDING = 1000      # incomplete samples the controller keeps (sync or measurement missing)
_MAX_XI_HISTORY = 100_000  # master samples the plant keeps for decoding delayed commands
_GUARD_NAMES_PLANT = ('xi', 'xi_used', 'limit', 'count')
_GUARD_NAMES_CONTROLLER = ('xi_hat', 'xi_used', 'limit', 'count')


def _chua_params(p) -> ChuaParameters:
    return ChuaParameters(alpha=float(p['chua_alpha']), beta=float(p['chua_beta']),
                          m0=float(p['chua_m0']), m1=float(p['chua_m1']), bp=float(p['chua_bp']),
                          time_scale=float(p['chua_time_scale']))


def _encoding_params(p) -> EncodingParameters:
    return EncodingParameters(eps=float(p['encoding_eps']), guard=float(p['encoding_guard']),
                              xi_bound=float(p['encoding_xi_bound']),
                              allow_clipping_on_attractor=bool(p['encoding_allow_clipping_on_attractor']))


class ContinuousPlant:
    """:class:`AttitudePlant` (RK4, held torque) behind the plant node's ``x`` / ``step(u)`` interface."""

    def __init__(self, inertia_kg_m2, x0, period_s: float, substeps: int):
        A, B, C = continuous_model(inertia_kg_m2)
        self.core = AttitudePlant(A, B, C, np.asarray(x0, dtype=float), int(substeps))
        self.period_s = float(period_s)

    @property
    def x(self):
        return self.core.x

    def step(self, u):
        self.core.hold(np.asarray(u, dtype=float))
        self.core.advance(0.0, self.period_s)
        return self.core.x


class PlantEncoding:
    """Plant side: continuous-time plant, master circuit, decoder (module docstring)."""

    def __init__(self, node, p: dict):
        self.node = node
        self.period_s = float(p['sample_time_s'])
        self.pub_sync = node.io.publisher('/plant/chua_sync')
        self.pub_guard = node.io.publisher('/plant/encoding_guard')
        if p['continuous_time'] and p['model'] == 'linear':
            node.plant = ContinuousPlant(p['inertia_kg_m2'], p['initial_state'], self.period_s,
                                         int(p['continuous_substeps']))
        self.master = self.decoder = None
        self.substeps = int(p['chua_substeps'])
        self._xi_by_stamp: OrderedDict[int, float] = OrderedDict()
        if p['chua_enabled']:
            self.master = ChuaMaster(_chua_params(p), list(p['chua_master_initial_state']))
            self.decoder = Decoder(_encoding_params(p), float(p['encoding_start_s']),
                                   bool(p['encoding_enabled']))

    def advance(self) -> None:
        """Advance the master over one link period (called with every plant step)."""
        if self.master is not None:
            self.master.advance(0.0, self.period_s, self.substeps)

    def publish_sample(self, t_ns: int) -> None:
        """Publish ``xi(t_k)`` after the plant's sample ``k``; remember it for the decoder."""
        if self.master is None:
            return
        xi = float(self.master.xi)
        self._xi_by_stamp[t_ns] = xi
        if len(self._xi_by_stamp) > _MAX_XI_HISTORY:   # no command for that long: forget the oldest
            self._xi_by_stamp.popitem(last=False)
        self.pub_sync.publish(joint_state(t_ns, ('xi',), (xi,), 'chua'))

    def decode(self, t_ns: int, u):
        """``u_rx = u / (1 + eps xi(t_cmd))`` for a command stamped ``t_ns`` (None: reject it)."""
        if self.decoder is None:
            return u
        xi = self._xi_by_stamp.get(t_ns)
        if xi is None:
            self.node.get_logger().error(
                f'rejected torque command stamped t={t_ns * 1e-9:.6f} s: no master sample of that '
                'time to decode it with', throttle_duration_sec=5.0)
            return None
        while self._xi_by_stamp and next(iter(self._xi_by_stamp)) < t_ns:
            self._xi_by_stamp.popitem(last=False)   # older stamps are stale for the plant now
        u_rx = self.decoder.decode(t_ns / 1e9, u, xi)
        if bool(self.decoder.last_guard_active):
            limit = float(self.decoder.guard / self.decoder.eps)
            count = int(self.decoder.guard_count)
            self.pub_guard.publish(joint_state(t_ns, _GUARD_NAMES_PLANT,
                                               (xi, float(np.clip(xi, -limit, limit)), limit, count),
                                               'decoder'))
            self.node.get_logger().warning(
                f'decoder guard: eps |xi| = {float(self.decoder.eps) * abs(xi):.3f} > '
                f'{float(self.decoder.guard)} at t={t_ns * 1e-9:.3f} s, xi clipped ({count} so far)',
                throttle_duration_sec=5.0)
        return u_rx


class NetworkEncoding:
    """Network side: the sync scalar's link and the Lemma-1 attacker (module docstring)."""

    def __init__(self, node, p: dict):
        self.node = node
        self.period_s = float(p['sample_time_s'])
        self.pub_sync = node.io.publisher('/controller/chua_sync')
        self.pub_truth = node.io.publisher('/network/stealthy_attack')
        self.sync_link = LinkDirection(params=node.uplink.params,
                                       rng=stream(int(p['seed']), 'network/chua_sync'))
        node.io.subscription('/plant/chua_sync', self.on_plant_sync)
        self.attacker = None
        self._slot = -1
        if p['stealthy_attack_enabled']:
            inertia = p['stealthy_attack_model_inertia_kg_m2']
            A, B, _ = continuous_model(inertia)
            suite = sensor_suite(p['stealthy_attack_sensors'])
            K = pd_gains(inertia, p['stealthy_attack_natural_frequency_rad_s'],
                         p['stealthy_attack_damping_ratio'])
            self.params = StealthyAttackParameters(
                r_a_n_m=float(p['stealthy_attack_r_a_n_m']),
                target_axis=p['stealthy_attack_target_axis'],
                start_time_s=float(p['stealthy_attack_start_s']))
            self.attacker = StealthyAttacker(self.params, A, B, np.asarray(suite.C), K, n_substeps=1)
            self._names = (('active', 'u_a_x', 'u_a_y', 'u_a_z')
                           + tuple(f'y_a_{c}' for c in suite.channel_names)
                           + tuple(f'x_a_{s}' for s in STATE_NAMES))
            node.get_logger().info(f'Lemma-1 stealthy attack scheduled: r_a = {self.params.r_a_n_m} '
                                   f'N m on {self.params.target_axis} from t = '
                                   f'{self.params.start_time_s} s')

    # -- the sync scalar --------------------------------------------------------------------
    def on_plant_sync(self, msg) -> None:
        slot = self.node._slot_of(msg)
        self.sync_link.params = self.node.uplink.params   # the uplink's model, live changes too
        self.sync_link.offer(slot, msg)
        for m in self.sync_link.release(slot):
            self.pub_sync.publish(m)

    # -- the attacker -----------------------------------------------------------------------
    def _latch(self, slot: int) -> None:
        """Bring the attacker to slot ``slot``: advance its copy, latch ``u_a``, ``y_a``."""
        a = self.attacker
        while self._slot < slot:
            if self._slot >= 0:
                a.advance(0.0, self.period_s)
            self._slot += 1
            t_ns = tick_time_ns(self._slot, self.period_s)
            x_a = a.x_a.copy()
            a.inject(t_ns / 1e9)
            active = float(bool(a.is_active(t_ns / 1e9)))
            self.pub_truth.publish(joint_state(
                t_ns, self._names, np.concatenate([[active], a.u_a, a.y_a, x_a]),
                self.params.target_axis))

    def sensor(self, slot: int, msg):
        """The plant sample of slot ``slot`` with ``y_a`` added (a new message)."""
        if self.attacker is None or slot < 0:
            return msg
        self._latch(slot)
        y = joint_values(msg) + self.attacker.y_a
        return joint_state(stamp_ns(msg.header.stamp), msg.name, y, msg.header.frame_id)

    def actuator(self, slot: int, msg):
        """A torque command entering the link in slot ``slot`` with ``u_a`` added (a new message)."""
        if self.attacker is None or slot < 0:
            return msg
        self._latch(slot)
        u = wrench_torque(msg) + self.attacker.u_a
        return wrench(stamp_ns(msg.header.stamp), u, msg.header.frame_id)


class ControllerEncoding:
    """Controller side: observer + PD on ``x_hat``, slave circuit, encoder (module docstring)."""

    def __init__(self, node, p: dict):
        self.node = node
        self.enabled = bool(p['observer_enabled'])
        self.period_s = float(p['sample_time_s'])
        self.pub_residual = node.io.publisher('/controller/residual')
        self.pub_estimate = node.io.publisher('/controller/estimate')
        self.pub_guard = node.io.publisher('/controller/encoding_guard')
        node.io.subscription('/controller/chua_sync', self.on_sync)
        self.observer = self.slave = self.encoder = None
        self._pending: OrderedDict[int, dict] = OrderedDict()
        self._k_last = None
        self._last_stamp_ns = -1
        if not self.enabled:
            return
        A, B, _ = continuous_model(p['model_inertia_kg_m2'])
        C = np.asarray(node.suite.C)
        L = diagonal_observer_gain(A, C, p['observer_poles_rad_s'])
        self.observer = ObserverPD(A, B, C, node.K, L, np.asarray(p['observer_initial_state'], float),
                                   int(p['observer_substeps']))
        self.names = STATE_NAMES
        if p['chua_enabled']:
            self.chua_substeps = int(p['chua_substeps'])
            self.slave = ChuaSlave(_chua_params(p), float(p['chua_lc']),
                                   np.asarray(p['chua_slave_initial_state'], float),
                                   p['chua_coupling'])
            self.encoder = Encoder(_encoding_params(p), float(p['encoding_start_s']),
                                   bool(p['encoding_enabled']))
            self.names = STATE_NAMES + ('xi_hat',)

    # -- inputs, paired by stamp ---------------------------------------------------------------
    def on_measurement(self, msg) -> None:
        t_ns = stamp_ns(msg.header.stamp)
        y = joint_values(msg)
        if t_ns <= self._last_stamp_ns:
            return
        if y.shape != (self.node.suite.size,) or not np.all(np.isfinite(y)):
            self.node.get_logger().error(f'rejected measurement at t={t_ns * 1e-9:.3f} s: expected '
                                         f'{self.node.suite.size} finite values, got {y.tolist()}')
            return
        self._offer(t_ns, 'y', y)

    def on_sync(self, msg) -> None:
        if self.slave is None:
            return
        t_ns = stamp_ns(msg.header.stamp)
        xi = joint_values(msg)
        if t_ns <= self._last_stamp_ns:
            return
        if xi.shape != (1,) or not np.isfinite(xi[0]):
            self.node.get_logger().error(f'rejected sync scalar at t={t_ns * 1e-9:.3f} s: '
                                         f'expected one finite value, got {xi.tolist()}')
            return
        self._offer(t_ns, 'xi', xi[0])

    def _offer(self, t_ns: int, key: str, value) -> None:
        entry = self._pending.setdefault(t_ns, {})
        entry[key] = value
        if 'y' in entry and ('xi' in entry or self.slave is None):
            while self._pending and next(iter(self._pending)) <= t_ns:
                self._pending.popitem(last=False)
            self._sample(t_ns, entry['y'], entry.get('xi'))
        elif len(self._pending) > _MAX_PENDING:
            self._pending.popitem(last=False)

    # -- one link sample ----------------------------------------------------------------------
    def _sample(self, t_ns: int, y, xi_rx) -> None:
        k = int(round(t_ns / (self.period_s * 1e9)))
        obs, slave = self.observer, self.slave
        if self._k_last is not None:
            for i in range(k - self._k_last):
                if i == 1:   # a skipped sample: propagate open-loop (zero innovations)
                    obs.nu = np.zeros_like(obs.nu)
                    if slave is not None:
                        slave.e_held = np.zeros_like(slave.e_held)
                obs.advance(0.0, self.period_s)
                if slave is not None:
                    slave.advance(0.0, self.period_s, self.chua_substeps)
        self._k_last = k
        self._last_stamp_ns = t_ns
        u, r = obs.sample(y)
        values = list(obs.x_hat)
        u_tx = u
        if slave is not None:
            xi_hat = slave.xi_hat.copy()
            slave.receive(xi_rx)
            u_tx = self.encoder.encode(t_ns / 1e9, u, xi_hat)
            values.append(float(xi_hat))
            if bool(self.encoder.last_guard_active):
                self._report_guard(t_ns, float(xi_hat))
        self.node.pub_cmd.publish(wrench(t_ns, u_tx))
        self.pub_residual.publish(joint_state(t_ns, ('residual',), (float(r),), 'observer'))
        self.pub_estimate.publish(joint_state(t_ns, self.names, values, 'body'))

    def _report_guard(self, t_ns: int, xi_hat: float) -> None:
        enc = self.encoder
        limit = float(enc.guard / enc.eps)
        count = int(enc.guard_count)
        self.pub_guard.publish(joint_state(t_ns, _GUARD_NAMES_CONTROLLER,
                                           (xi_hat, float(np.clip(xi_hat, -limit, limit)), limit,
                                            count), 'encoder'))
        self.node.get_logger().warning(
            f'encoder guard: eps |xi_hat| = {float(enc.eps) * abs(xi_hat):.3f} > {float(enc.guard)} '
            f'at t={t_ns * 1e-9:.3f} s, xi_hat clipped ({count} so far)', throttle_duration_sec=5.0)
