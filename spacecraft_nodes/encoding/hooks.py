"""The nonlinear-encoding layer's hooks in the plant, network and controller nodes.

Each hook is a thin shell over the components of
:mod:`spacecraft_nodes.encoding.core.continuous_loop` and :mod:`.core.controller`, called in the
per-sample order documented there, so the graph reproduces
:func:`~spacecraft_nodes.encoding.core.continuous_loop.simulate_continuous_loop` sample for sample.
With the layer off (the default parameters) every point is a no-op.  One lockstep tick is one
link period ``T = sample_time_s``.

* :class:`PlantEncoding` -- with ``observer.enabled`` (and the ``linear`` model) provides the
  plant model ``x' = A_c x + B_c u`` integrated with RK4 at ``T / substeps`` (the observer
  integrates the same map, so ``x_hat = x`` is an exact fixed point and the un-attacked
  residual sits at the float64 floor).  The master Chua circuit advances with the plant and
  ``xi(t_k)`` is published on ``/plant/chua_sync`` after the sample; a command is decoded,
  ``u_rx = u / (1 + eps xi)``, with the ``xi`` *of its stamp* (a delayed command is decoded with
  the factor it was encoded with).
* :class:`NetworkEncoding` -- the sync scalar crosses its own link direction with the uplink's
  parameters (live changes included) and its own random stream.  The Lemma-1 attacker is
  latched once per slot ``k`` (``u_a,k``, ``y_a,k``), adds ``y_a,k`` to the plant sample ``k`` and
  ``u_a,k`` to the command entering the link in slot ``k``; ground truth on
  ``/network/stealthy_attack`` (every slot: from slot 0 with the scenario's attack, else from the
  tick of the first live start).  Framed link (``link.frame_samples`` ``F > 1``): the command
  stamped ``s`` acts in slot ``s + D`` (``D = F - 1``), so it gets the ``u_a`` of that slot (the
  copy is autonomous and is run ahead); each sample gets the ``y_a`` of its own slot.  Live commands of kind
  ``stealthy_attack`` start, change and stop it (:mod:`.scenario`, "Live command kind").
* :class:`ControllerEncoding` -- with ``observer.enabled`` takes over the control law: feeds the
  measurement and the sync scalar to :class:`~.core.controller.EncodedController` and publishes
  the command, ``/controller/residual`` and ``/controller/estimate``; framed, its observer
  integrates the command of ``D`` periods before (:class:`~.core.continuous_loop.ObserverPD`).
"""
from __future__ import annotations

from collections import OrderedDict, deque

import numpy as np

from spacecraft_nodes.core.control import diagonal_observer_gain, pd_gains
from spacecraft_nodes.core.link import LinkDirection, actuation_latency_samples
from spacecraft_nodes.core.model import STATE_NAMES, continuous_model
from spacecraft_nodes.core.rng import stream
from spacecraft_nodes.core.sensors import sensor_suite
from spacecraft_nodes.encoding.core.chua import ChuaMaster, ChuaParameters, ChuaSlave
from spacecraft_nodes.encoding.core.continuous_loop import AttitudePlant, ObserverPD
from spacecraft_nodes.encoding.core.controller import EncodedController
from spacecraft_nodes.encoding.core.encoding import Decoder, Encoder, EncodingParameters
from spacecraft_nodes.encoding.core.stealthy_attack import StealthyAttacker, StealthyAttackParameters
from spacecraft_nodes.encoding.scenario import NO_END_S
from spacecraft_nodes.graph.commands import CommandError
from spacecraft_nodes.graph.hooks import Hook
from spacecraft_nodes.graph.messages import (joint_state, joint_state_cdr, joint_state_view, joint_values, stamp_ns,
                                             tick_time_ns, wrench_torque, wrench_view)

__all__ = ['ContinuousPlant', 'PlantEncoding', 'NetworkEncoding', 'ControllerEncoding']

_MAX_XI_HISTORY = 100_000  # master samples the plant keeps for decoding delayed commands
_GUARD_NAMES = {'decoder': ('xi', 'xi_used', 'limit', 'count'),
                'encoder': ('xi_hat', 'xi_used', 'limit', 'count')}


def _chua_params(p) -> ChuaParameters:
    return ChuaParameters(alpha=float(p['chua.alpha']), beta=float(p['chua.beta']),
                          m0=float(p['chua.m0']), m1=float(p['chua.m1']), bp=float(p['chua.bp']),
                          time_scale=float(p['chua.time_scale']))


def _encoding_params(p) -> EncodingParameters:
    return EncodingParameters(eps=float(p['encoding.eps']), guard=float(p['encoding.guard']),
                              xi_bound=float(p['encoding.xi_bound']),
                              allow_clipping_on_attractor=bool(p['encoding.allow_clipping_on_attractor']))


def _report_guard(host, pub, side, t_ns: int, xi: float, coder) -> None:
    """Publish and log one clipped ``xi`` of the encoder or decoder (``/*/encoding_guard``)."""
    limit = float(coder.guard / coder.eps)
    count = int(coder.guard_count)
    pub.publish(joint_state(t_ns, _GUARD_NAMES[side], (xi, float(np.clip(xi, -limit, limit)),
                                                       limit, count), side))
    symbol = _GUARD_NAMES[side][0]
    host.logger.warning(
        f'{side} guard: eps |{symbol}| = {float(coder.eps) * abs(xi):.3f} > {float(coder.guard)} '
        f'at t={t_ns * 1e-9:.3f} s, {symbol} clipped ({count} so far)', throttle_duration_sec=5.0)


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


class PlantEncoding(Hook):
    """Plant side: continuous-time plant, master circuit, decoder (module docstring)."""

    def __init__(self, host):
        p = self.p = host.params
        self.host = host
        self.period_s = float(p['sample_time_s'])
        self.pub_sync = host.publisher('/plant/chua_sync')
        self.pub_guard = host.publisher('/plant/encoding_guard')
        self.master = self.decoder = None
        self.substeps = int(p['chua.substeps'])
        self._xi_by_stamp: OrderedDict[int, float] = OrderedDict()
        if p['chua.enabled']:
            self.master = ChuaMaster(_chua_params(p), list(p['chua.master_initial_state']))
            self.decoder = Decoder(_encoding_params(p), float(p['encoding.start_s']),
                                   bool(p['encoding.enabled']))

    def plant_model(self):
        p = self.p
        if p['observer.enabled'] and p['plant.model'] == 'linear':
            x0 = list(p['plant.initial_rate_rad_s']) + list(p['plant.initial_attitude_rad'])
            return ContinuousPlant(p['plant.inertia_kg_m2'], x0, self.period_s,
                                   int(p['observer.substeps']))
        return None

    def advance(self) -> None:
        """Advance the master over one link period (with every plant step)."""
        if self.master is not None:
            self.master.advance(0.0, self.period_s, self.substeps)

    def after_sample(self, t_ns: int) -> None:
        """Publish ``xi(t_k)`` after the plant's sample ``k``; remember it for the decoder."""
        if self.master is None:
            return
        xi = float(self.master.xi)
        self._xi_by_stamp[t_ns] = xi
        if len(self._xi_by_stamp) > _MAX_XI_HISTORY:   # no command for that long: forget the oldest
            self._xi_by_stamp.popitem(last=False)
        self.pub_sync.publish(joint_state_cdr(t_ns, ('xi',), (xi,), 'chua'))

    def decode_command(self, t_ns: int, u):
        """``u_rx = u / (1 + eps xi(t_cmd))`` for a command stamped ``t_ns`` (None: reject it)."""
        if self.decoder is None:
            return u
        xi = self._xi_by_stamp.get(t_ns)
        if xi is None:
            self.host.logger.error(
                f'rejected torque command stamped t={t_ns * 1e-9:.6f} s: no master sample of that '
                'time to decode it with', throttle_duration_sec=5.0)
            return None
        while self._xi_by_stamp and next(iter(self._xi_by_stamp)) < t_ns:
            self._xi_by_stamp.popitem(last=False)   # older stamps are stale for the plant now
        u_rx = self.decoder.decode(t_ns / 1e9, u, xi)
        if bool(self.decoder.last_guard_active):
            _report_guard(self.host, self.pub_guard, 'decoder', t_ns, xi, self.decoder)
        return u_rx


class NetworkEncoding(Hook):
    """Network side: the sync scalar's link and the Lemma-1 attacker (module docstring)."""

    def __init__(self, host):
        p = host.params
        self.host = host
        self.period_s = float(p['sample_time_s'])
        self.pub_sync = host.publisher('/controller/chua_sync')
        self.pub_truth = host.publisher('/network/stealthy_attack')
        self.sync_link = LinkDirection(params=host.uplink_parameters(),
                                       rng=stream(int(p['seed']), 'network/chua_sync'))
        host.subscribe('/plant/chua_sync', self.on_plant_sync)
        self.attacker = None
        self.attack_name = None     # the name a live command refers to the attack by
        self._slot = -1
        self._latency = actuation_latency_samples(int(p['link.frame_samples']))
        self._latched: dict[int, tuple] = {}   # slot -> (u_a, y_a) latched for it
        self._truth_pending: deque = deque()    # framed: (slot, ground truth) latched ahead
        inertia = p['controller.model_inertia_kg_m2']
        self._A, self._B, _ = continuous_model(inertia)
        suite = sensor_suite(p['plant.sensors'])
        self._C = np.asarray(suite.C)
        self._K = pd_gains(inertia, p['controller.natural_frequency_rad_s'],
                           p['controller.damping_ratio'])
        self._names = (('active', 'u_a_x', 'u_a_y', 'u_a_z')
                       + tuple(f'y_a_{c}' for c in suite.channel_names)
                       + tuple(f'x_a_{s}' for s in STATE_NAMES))
        host.handle('stealthy_attack', self.on_command)
        if p['stealthy_attack.enabled']:
            end_s = float(p['stealthy_attack.end_s'])
            self._arm('scenario', StealthyAttackParameters(
                r_a_n_m=float(p['stealthy_attack.r_a_n_m']),
                target_axis=p['stealthy_attack.target_axis'],
                start_time_s=float(p['stealthy_attack.start_s']),
                end_time_s=None if end_s == NO_END_S else end_s))
            host.logger.info(f'Lemma-1 stealthy attack scheduled: {self._describe()}')

    def _arm(self, name: str, params: StealthyAttackParameters, tick: int = 0) -> None:
        """A new attacker (copy at ``x_a = 0``) with ``params``, known by ``name``; its ground
        truth is published from slot ``tick`` on (the slots before it are not replayed)."""
        self.params = params
        self.attack_name = name
        self.attacker = StealthyAttacker(params, self._A, self._B, self._C, self._K, n_substeps=1)
        self._slot = max(self._slot, tick - 1)

    def _describe(self) -> str:
        a = self.params
        end = '' if a.end_time_s is None else f' to t = {a.end_time_s:g} s'
        return f'r_a = {a.r_a_n_m:g} N m on {a.target_axis} from t = {a.start_time_s:g} s{end}'

    # -- live commands (kind 'stealthy_attack') -------------------------------------------------
    def _running(self, t_s: float) -> bool:
        """An attack is active at ``t_s`` or scheduled to start later."""
        return self.attack_name is not None and t_s < self.params.end_or_never_s - 1e-9

    def on_command(self, cmd, spec, tick: int) -> None:
        """``start`` / ``change`` / ``stop`` the attack from the tick ``tick`` (module docstring)."""
        t_s = tick_time_ns(tick, self.period_s) / 1e9
        running = self._running(t_s)
        if cmd.action == 'start' and running:
            raise CommandError(f'a stealthy attack named {self.attack_name!r} is running already; '
                               'change or stop it')
        if cmd.action != 'start' and (not running or cmd.name != self.attack_name):
            raise CommandError(f'no running stealthy attack named {cmd.name!r} (running: '
                               f'{self.attack_name if running else "none"})')
        if cmd.action == 'stop':
            if t_s > self.params.start_time_s + 1e-9:
                self._replace(end_time_s=t_s)
            else:                           # stopped before it began: it never runs
                self.attacker.start_time_s = np.float64(np.inf)
                self.attack_name = None
        else:
            if cmd.action == 'change' and spec.start_s is not None:
                raise CommandError('spec.start_s: a running attack keeps its start; stop it and '
                                   'start a new one')
            if spec.start_s is not None and spec.start_s < t_s - 1e-9:
                raise CommandError(f'spec.start_s: {spec.start_s:g} s is before the tick the '
                                   f'command takes effect ({t_s:g} s)')
            if spec.end_s is not None and spec.end_s <= t_s + 1e-9:
                raise CommandError(f'spec.end_s: {spec.end_s:g} s is not after the tick the '
                                   f'command takes effect ({t_s:g} s)')
            if cmd.action == 'start':
                self._arm(cmd.name, StealthyAttackParameters(
                    r_a_n_m=float(spec.r_a_n_m), target_axis=spec.target_axis,
                    start_time_s=t_s if spec.start_s is None else float(spec.start_s),
                    end_time_s=spec.end_s), tick)
            else:
                self._replace(r_a_n_m=float(spec.r_a_n_m), target_axis=spec.target_axis,
                              end_time_s=spec.end_s)
        what = self._describe() if cmd.action != 'stop' else 'stopped'
        self.host.logger.info(f'tick {tick} (t={t_s:g} s): stealthy attack {cmd.action} '
                              f'{cmd.name}: {what}')

    def _replace(self, **changes) -> None:
        """New parameters for the running attacker; its copy ``x_a`` goes on (still stealthy)."""
        from dataclasses import replace

        self.params = replace(self.params, **changes)
        a = self.attacker
        a.params = self.params
        a.r_a = self.params.r_a_vector()
        a.start_time_s = np.float64(self.params.start_time_s)
        a.end_time_s = np.float64(self.params.end_or_never_s)

    def on_plant_sync(self, msg) -> None:
        slot = self.host.slot_of(msg)
        self.sync_link.params = self.host.uplink_parameters()   # the uplink's model, live changes too
        self.sync_link.offer(slot, msg)
        for m in self.sync_link.release(slot):
            self.pub_sync.publish(m)

    def _latch(self, slot: int) -> None:
        """Bring the attacker to slot ``slot``: advance its copy, latch ``u_a``, ``y_a``."""
        a = self.attacker
        while self._slot < slot:
            if self._slot >= 0:
                a.advance(0.0, self.period_s)
            self._slot += 1
            t_ns = tick_time_ns(self._slot, self.period_s)
            a.inject(t_ns / 1e9)
            self._latched[self._slot] = (a.u_a, a.y_a)
            self._latched.pop(self._slot - 2 * self._latency - 2, None)
            active = float(bool(a.is_active(t_ns / 1e9)))
            truth = joint_state_cdr(t_ns, self._names, np.concatenate([[active], a.u_a, a.y_a, a.x_a]),
                                    self.params.target_axis)
            if self._latency:   # framed: published with its slot's sample (none past the run)
                self._truth_pending.append((self._slot, truth))
            else:
                self.pub_truth.publish(truth)

    def _publish_truth(self, slot: int) -> None:
        """Framed link: the ground truth of every slot up to ``slot`` latched ahead."""
        while self._truth_pending and self._truth_pending[0][0] <= slot:
            self.pub_truth.publish(self._truth_pending.popleft()[1])

    def forward_sample(self, slot: int, msg):
        """The plant sample of slot ``slot`` with ``y_a`` added (a new message)."""
        if self.attacker is None or slot < 0:
            return msg
        self._latch(slot)
        if self._latency:
            self._publish_truth(slot)
        y = joint_values(msg) + self._latched.get(slot, (None, self.attacker.y_a))[1]
        return joint_state_view(stamp_ns(msg.header.stamp), msg.name, y, msg.header.frame_id)

    def forward_command(self, slot: int, msg):
        """A torque command entering the link in slot ``slot`` with ``u_a`` added (a new message)."""
        if self.attacker is None or slot < 0:
            return msg
        if self._latency:       # framed: the u_a of the slot this command acts in
            slot = self.host.slot_of(msg) + self._latency
        self._latch(slot)
        u = wrench_torque(msg) + self._latched.get(slot, (self.attacker.u_a, None))[0]
        return wrench_view(stamp_ns(msg.header.stamp), u, msg.header.frame_id)


class ControllerEncoding(Hook):
    """Controller side: the topics of :class:`~.core.controller.EncodedController`."""

    def __init__(self, host):
        p = host.params
        self.host = host
        self.pub_residual = host.publisher('/controller/residual')
        self.pub_estimate = host.publisher('/controller/estimate')
        self.pub_guard = host.publisher('/controller/encoding_guard')
        host.subscribe('/controller/chua_sync', self.on_sync)
        self.core = None
        if not p['observer.enabled']:
            return
        A, B, _ = continuous_model(p['controller.model_inertia_kg_m2'])
        C = np.asarray(host.suite.C)
        L = diagonal_observer_gain(A, C, p['observer.poles_rad_s'])
        observer = ObserverPD(A, B, C, host.K, L, np.asarray(p['observer.initial_state'], float),
                              int(p['observer.substeps']),
                              actuation_latency_samples(int(p['link.frame_samples'])))
        slave = encoder = None
        self.names = STATE_NAMES
        if p['chua.enabled']:
            slave = ChuaSlave(_chua_params(p), float(p['chua.lc']),
                              np.asarray(p['chua.slave_initial_state'], float), p['chua.coupling'])
            encoder = Encoder(_encoding_params(p), float(p['encoding.start_s']),
                              bool(p['encoding.enabled']))
            self.names = STATE_NAMES + ('xi_hat',)
        self.core = EncodedController(observer, float(p['sample_time_s']), slave, encoder,
                                      int(p['chua.substeps']))

    def control(self, msg) -> bool:
        if self.core is None:
            return False
        t_ns = stamp_ns(msg.header.stamp)
        y = joint_values(msg)
        if t_ns <= self.core.last_stamp_ns:
            return True
        size = self.host.suite.size
        if y.shape != (size,) or not np.all(np.isfinite(y)):
            self.host.logger.error(f'rejected measurement at t={t_ns * 1e-9:.3f} s: expected '
                                   f'{size} finite values, got {y.tolist()}')
            return True
        self._publish(self.core.offer(t_ns, 'y', y))
        return True

    def on_sync(self, msg) -> None:
        if self.core is None or not self.core.needs_sync:
            return
        t_ns = stamp_ns(msg.header.stamp)
        xi = joint_values(msg)
        if t_ns <= self.core.last_stamp_ns:
            return
        if xi.shape != (1,) or not np.isfinite(xi[0]):
            self.host.logger.error(f'rejected sync scalar at t={t_ns * 1e-9:.3f} s: '
                                   f'expected one finite value, got {xi.tolist()}')
            return
        self._publish(self.core.offer(t_ns, 'xi', xi[0]))

    def _publish(self, sample) -> None:
        if sample is None:
            return
        t_ns = sample.t_ns
        values = list(sample.x_hat)
        if sample.xi_hat is not None:
            values.append(sample.xi_hat)
            if sample.guard_active:
                _report_guard(self.host, self.pub_guard, 'encoder', t_ns, sample.xi_hat,
                              self.core.encoder)
        self.host.publish_command(t_ns, sample.u_tx)
        self.pub_residual.publish(joint_state_cdr(t_ns, ('residual',), (sample.residual,), 'observer'))
        self.pub_estimate.publish(joint_state_cdr(t_ns, self.names, values, 'body'))
