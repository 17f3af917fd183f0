"""``spacecraft demo {sse,encoding}``: the report's two interactive demos, on the real graph.

    spacecraft demo sse [--port 8080] [--in-process] [--bag-root bags]
    spacecraft demo encoding [--port 8080] [--in-process] [--bag-root bags]

Each starts the scenario's graph paced at real time (recorded like any run, one bag per graph
under ``--bag-root``) and a web page on ``http://127.0.0.1:PORT/`` (no internet: the page and its
hand-written canvas plots are in ``static/``).  The page shows the report's panels live and its
controls send real commands on ``/sim/command`` - the envelope ``spacecraft inject`` builds and
validates, answered on ``/sim/command_status`` like any other:

* **sse**: attack sensor 1-9 with a bias of the given magnitude (``sensor_attack`` start/stop);
  "Add redundant summation sensors" restarts the graph with the nine-sensor suite (a restart:
  the suite is a property of the plant) and re-applies the attack once it runs.
* **encoding**: launch and stop the Lemma-1 stealthy attack (``stealthy_attack`` start/stop);
  a new eps restarts the graph (eps is a parameter of the encoder; 0 = the classical loop).

The page reads ``GET /api/state`` (JSON, :meth:`~.demo_state.DemoState.snapshot`) and posts its
controls to ``POST /api/action``.  The web server's socket opens before the run moves into its
private network namespace, so the browser on this machine reaches the page while nothing outside
reaches the graph.  Ctrl-C ends the demo (exit 130, bag closed).
"""
from __future__ import annotations

import json
import sys
import threading
import time
import uuid
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from pathlib import Path

import numpy as np

from spacecraft_nodes.errors import LiveViewError
from spacecraft_nodes.live.demo_state import (DemoState, decoder_verdict, encoding_watch_text,
                                              sse_watch_text)
from spacecraft_nodes.live.observer import Observer, watch

__all__ = ['register', 'run_demo', 'DemoController', 'DemoServer', 'DemoError', 'SseFeed', 'EncodingFeed',
           'demo_scenario', 'DEMO_DURATION_S']

DEG = 180.0 / np.pi
DEFAULT_PORT = 8080
#: how long one demo graph runs at most (s of simulation time); a restart starts a new one
DEMO_DURATION_S = {'sse': 3600.0, 'encoding': 600.0}
ATTACK_NAME = 'demo_attack'
STEALTHY_NAME = 'demo_stealthy'
SSE_DEFAULTS = {'suite': 'six', 'sensor': 4, 'magnitude': 5.0, 'attacking': False}
ENCODING_DEFAULTS = {'eps': 0.15, 'stealthy': False, 'r_a_n_m': 1.0}


DemoError = LiveViewError   # a control the page sent that cannot be carried out (HTTP 400)


def demo_scenario(kind: str, config: dict, duration_s: float | None = None):
    """The scenario of one demo graph for the page's ``config``."""
    from spacecraft_nodes.scenario import load_scenario

    duration = DEMO_DURATION_S[kind] if duration_s is None else duration_s
    if kind == 'sse':
        return load_scenario('sse_roll_angle_attack', ['sensor_attacks=[]', f'duration_s={duration}',
                                                       f'plant.sensors={config["suite"]}'])
    eps = float(config['eps'])
    sets = [f'duration_s={duration}', 'stealthy_attack.enabled=false',
            f'encoding.enabled={"true" if eps > 0 else "false"}'] + ([f'encoding.eps={eps}'] if eps > 0 else [])
    return load_scenario('stealthy_attack_encoded', sets)


def _command(kind: str, action: str, name: str, spec: dict | None = None) -> str:
    from spacecraft_nodes.graph.commands import CommandError, parse_command
    from spacecraft_nodes.run.inject import build_command

    text = build_command(kind, action, name, json.dumps(spec or {}), command_id=f'demo-{uuid.uuid4().hex[:6]}')
    try:
        parse_command(text)
    except CommandError as exc:
        raise DemoError(str(exc)) from None
    return text


class _Feed(Observer):
    """The demo's observer: feeds :class:`DemoState` and publishes the page's commands."""

    node_name = 'demo_page'
    topics: tuple = ()

    def __init__(self, state: DemoState, pending_commands: list[str], quit_event=None):
        super().__init__()
        self.state = state
        self.quit = quit_event or threading.Event()
        self._queue = list(pending_commands)
        self._queue_lock = threading.Lock()
        self.restart_config: dict | None = None

    def end_requested(self) -> bool:
        return self.restart_config is not None or self.quit.is_set()

    def send(self, text: str) -> None:
        with self._queue_lock:
            self._queue.append(text)

    def subscribe(self, node, topics) -> None:
        from rclpy.clock import Clock, ClockType
        from std_msgs.msg import String

        from spacecraft_nodes.graph.contract import load_contract

        contract = load_contract()
        spec = contract.topic('/sim/command')
        self._pub = node.create_publisher(String, spec.name, spec.qos.profile())
        for name in self.topics + ('/clock', '/sim/command_status'):
            watch(node, contract.topic(name), lambda m, _n=name: self._on(_n, m))
        node.create_timer(0.05, self._drain, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _drain(self) -> None:
        from std_msgs.msg import String

        if self._pub.get_subscription_count() == 0 or self.state.phase != 'running':
            return
        with self._queue_lock:
            queue, self._queue = self._queue, []
        for text in queue:
            self._pub.publish(String(data=text))

    def _on(self, topic: str, msg) -> None:
        st = self.state
        with st.lock:
            if topic == '/clock':
                st.t_s = msg.clock.sec + msg.clock.nanosec * 1e-9
                st.phase = 'running'
            elif topic == '/sim/command_status':
                try:
                    status = json.loads(msg.data)
                except ValueError:
                    return
                if isinstance(status, dict):
                    st.statuses.append({**status, 'seen_t_s': round(st.t_s, 3)})
            else:
                t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
                self.on_sample(topic, t, msg)

    def on_sample(self, topic: str, t_s: float, msg) -> None:
        raise NotImplementedError


class SseFeed(_Feed):
    """Secure-estimator panels: pi_S per subset (log scale), and on the watched channel the true
    value C_i x, the secure estimate C_i x_hat and the received (possibly attacked) y_i."""

    topics = ('/plant/state_truth', '/secure_estimator/state', '/controller/measurement',
              '/network/attack_truth', '/secure_estimator/trusted_subset', '/secure_estimator/scores')
    PERIOD_S, WINDOW_S = 0.1, 60.0

    def __init__(self, state, pending, suite, quit_event=None):
        super().__init__(state, pending, quit_event)
        self.suite = suite
        self._truth = None
        self._attack = None

    def _add(self, name, t, v, reduce='mean'):
        self.state.add(name, t, v, period_s=self.PERIOD_S, window_s=self.WINDOW_S, reduce=reduce)

    def on_sample(self, topic, t, msg):
        st, i = self.state, int(self.state.config['sensor']) - 1
        row = self.suite.C[i]
        unit = DEG
        if topic == '/plant/state_truth':
            self._truth = np.asarray(msg.position)
            self._add('true', t, float(row @ self._truth) * unit)
        elif topic == '/secure_estimator/state':
            self._add('estimate', t, float(row @ np.asarray(msg.position)) * unit)
        elif topic == '/controller/measurement':
            self._add('measured', t, float(msg.position[i]) * unit)
        elif topic == '/network/attack_truth':
            self._attack = list(msg.position)
        elif topic == '/secure_estimator/scores':
            st.latest['scores'] = {n: float(v) for n, v in zip(msg.name, msg.position)}
            for n, v in zip(msg.name, msg.position):
                self._add(f'pi:{n}', t, max(float(v), 1e-12))
        elif topic == '/secure_estimator/trusted_subset':
            attack = self._attack if self._attack is not None else [0.0] * len(msg.position)
            st.latest['verdict'] = decoder_verdict(attack, list(msg.position), list(msg.name))
            st.latest['trusted'] = [n for n, f in zip(msg.name, msg.position) if f > 0.5]
            st.latest['names'] = list(msg.name)
        st.latest['watch'] = sse_watch_text(
            int(st.config['sensor']) if st.config.get('attacking') else None,
            self.suite.channel_names, self.suite.name)


class EncodingFeed(_Feed):
    """Encoding panels: the master circuit's delay portrait (xi(t), xi(t - tau)), the residual
    ||y - C x_hat|| (log) with the alarm threshold mu, true pitch vs the deceived estimate, and
    the attacker's u_a(t) on its axis."""

    topics = ('/plant/chua_sync', '/controller/estimate', '/plant/state_truth', '/controller/residual',
              '/encoding_detector/alarm', '/network/stealthy_attack')
    PERIOD_S, WINDOW_S = 0.02, 40.0
    TAU_S = 0.05                 # delay of the portrait
    PORTRAIT_POINTS = 3000

    def __init__(self, state, pending, sample_time_s, quit_event=None):
        super().__init__(state, pending, quit_event)
        from collections import deque

        self._lag = max(1, int(round(self.TAU_S / sample_time_s)))
        self._xi = deque(maxlen=self._lag + 1)
        self._every = max(1, int(round(0.005 / sample_time_s)))
        self._n = 0
        self._portrait = deque(maxlen=self.PORTRAIT_POINTS)
        self._xi_now = None

    def _add(self, name, t, v, reduce='mean'):
        self.state.add(name, t, v, period_s=self.PERIOD_S, window_s=self.WINDOW_S, reduce=reduce)

    def on_sample(self, topic, t, msg):
        st = self.state
        if topic == '/plant/chua_sync':
            xi = float(msg.position[0])
            self._xi.append(xi)
            self._xi_now = xi
            self._n += 1
            if len(self._xi) > self._lag and self._n % self._every == 0:
                self._portrait.append((round(xi, 4), round(self._xi[0], 4)))
                st.latest['portrait'] = list(self._portrait)
        elif topic == '/controller/estimate':
            pos = dict(zip(msg.name, msg.position))
            self._add('theta_estimate', t, pos['theta'] * DEG)
            if 'xi_hat' in pos and self._xi_now is not None:
                st.latest['sync_error'] = abs(pos['xi_hat'] - self._xi_now)
        elif topic == '/plant/state_truth':
            self._add('theta_true', t, dict(zip(msg.name, msg.position))['theta'] * DEG)
        elif topic == '/controller/residual':
            self._add('residual', t, max(float(msg.position[0]), 1e-18), reduce='max')
        elif topic == '/encoding_detector/alarm':
            pos = dict(zip(msg.name, msg.position))
            st.latest['alarm'] = bool(pos.get('alarm', 0.0) > 0.5)
            st.latest['mu'] = pos.get('mu') if np.isfinite(pos.get('mu', np.nan)) else None
        elif topic == '/network/stealthy_attack':
            pos = dict(zip(msg.name, msg.position))
            axis = {'roll': 'u_a_x', 'pitch': 'u_a_y', 'yaw': 'u_a_z'}.get(msg.header.frame_id, 'u_a_y')
            self._add('u_a', t, pos.get(axis, 0.0))
            st.latest['attack_active'] = bool(pos.get('active', 0.0) > 0.5)
        st.latest['watch'] = encoding_watch_text(bool(st.latest.get('attack_active')),
                                                 float(st.config['eps']) > 0, bool(st.latest.get('alarm')))


class DemoController:
    """Turns the page's controls into commands on the running graph, or into a restart."""

    def __init__(self, kind: str, state: DemoState):
        self.kind = kind
        self.state = state
        self.config = dict(SSE_DEFAULTS if kind == 'sse' else ENCODING_DEFAULTS)
        self.feed: _Feed | None = None
        self._lock = threading.Lock()

    # -- what the graph needs once it runs --------------------------------------------------------
    def startup_commands(self) -> list[str]:
        """The commands that put a (re)started graph into the page's state."""
        c = self.config
        if self.kind == 'sse' and c['attacking']:
            return [self._attack_start(c['suite'], c['sensor'], c['magnitude'])]
        if self.kind == 'encoding' and c['stealthy']:
            return [self._stealthy_start(c['r_a_n_m'])]
        return []

    @staticmethod
    def _attack_start(suite_name: str, sensor: int, magnitude: float) -> str:
        from spacecraft_nodes.core.sensors import sensor_suite

        suite = sensor_suite(suite_name)
        unit = 'bias_deg_s' if suite.channel_names[int(sensor) - 1].startswith('gyro_') else 'bias_deg'
        return _command('sensor_attack', 'start', ATTACK_NAME,
                        {'type': 'bias', 'sensor': int(sensor), unit: float(magnitude)})

    @staticmethod
    def _stealthy_start(r_a_n_m: float) -> str:
        return _command('stealthy_attack', 'start', STEALTHY_NAME, {'r_a_n_m': float(r_a_n_m), 'target_axis': 'pitch'})

    # -- the page's controls ----------------------------------------------------------------------
    def act(self, body: dict) -> dict:
        """Carry out one control; return what was done.  Raises :class:`DemoError`."""
        if not isinstance(body, dict) or not isinstance(body.get('action'), str):
            raise DemoError('expected a JSON object with an "action"')
        with self._lock:
            handler = getattr(self, f'_act_{self.kind}_{body["action"]}', None)
            if handler is None:
                raise DemoError(f'unknown action {body["action"]!r} for the {self.kind} demo')
            return handler(body)

    def _number(self, body, key, lo, hi):
        try:
            value = float(body[key])
        except (KeyError, TypeError, ValueError):
            raise DemoError(f'{key}: expected a number') from None
        if not lo <= value <= hi:
            raise DemoError(f'{key}: must be between {lo:g} and {hi:g}, got {value:g}')
        return value

    def _send(self, texts: list[str]) -> None:
        """Queue ``texts`` on the running graph (before the config changes: a refused control
        leaves the page's state as it was)."""
        if self.feed is None:
            raise DemoError('the graph is not running yet; try again in a moment')
        for text in texts:
            self.feed.send(text)

    def _publish_config(self) -> None:
        with self.state.lock:
            self.state.config = dict(self.config)

    def _restart(self, config: dict, message: str) -> dict:
        """End the running graph; the next one runs ``config`` (checked as a scenario first)."""
        from spacecraft_nodes.errors import ScenarioError

        if self.feed is None:
            raise DemoError('the graph is not running yet; try again in a moment')
        try:
            demo_scenario(self.kind, config)
        except ScenarioError as exc:
            raise DemoError(str(exc).split(': ', 2)[-1]) from None
        self.config = dict(config)
        self.feed.restart_config = dict(config)
        with self.state.lock:
            self.state.phase = 'restarting'
            self.state.message = message
        return {'done': 'restart', 'message': message}

    def _act_sse_attack(self, body):
        from spacecraft_nodes.core.sensors import sensor_suite

        n = sensor_suite(self.config['suite']).size
        sensor = int(self._number(body, 'sensor', 1, 9))
        if sensor > n:
            raise DemoError(f'sensor {sensor}: the {self.config["suite"]}-sensor suite has sensors 1-{n}; '
                            f'tick "Add redundant summation sensors" for 7-9')
        magnitude = self._number(body, 'magnitude', -90, 90) if 'magnitude' in body else self.config['magnitude']
        texts = [_command('sensor_attack', 'stop', ATTACK_NAME)] if self.config['attacking'] else []
        texts.append(self._attack_start(self.config['suite'], sensor, magnitude))
        self._send(texts)
        self.config.update(sensor=sensor, magnitude=magnitude, attacking=True)
        self._publish_config()
        return {'done': 'attack', 'commands': [json.loads(t) for t in texts]}

    def _act_sse_stop_attack(self, _body):
        if not self.config['attacking']:
            return {'done': 'nothing: no attack running'}
        self._send([_command('sensor_attack', 'stop', ATTACK_NAME)])
        self.config['attacking'] = False
        self._publish_config()
        return {'done': 'stop_attack'}

    def _act_sse_suite(self, body):
        suite = 'nine' if body.get('nine') else 'six'
        if suite == self.config['suite']:
            return {'done': f'nothing: the {suite}-sensor suite runs already'}
        config = {**self.config, 'suite': suite}
        if suite == 'six' and int(config['sensor']) > 6:
            config.update(sensor=4, attacking=False)
        return self._restart(config, f'restarting the graph with the {suite}-sensor suite'
                             + (' (the attack is applied again once it runs)' if config['attacking'] else ''))

    def _act_encoding_stealthy(self, body):
        on = bool(body.get('on'))
        r_a = self._number(body, 'r_a_n_m', -100, 100) if 'r_a_n_m' in body else self.config['r_a_n_m']
        if on == self.config['stealthy']:
            return {'done': 'nothing: already ' + ('on' if on else 'off')}
        self._send([self._stealthy_start(r_a) if on else _command('stealthy_attack', 'stop', STEALTHY_NAME)])
        self.config.update(stealthy=on, r_a_n_m=r_a)
        self._publish_config()
        return {'done': 'stealthy ' + ('start' if on else 'stop')}

    def _act_encoding_eps(self, body):
        eps = self._number(body, 'value', 0.0, 0.5)
        return self._restart({**self.config, 'eps': eps, 'stealthy': False}, f'restarting the graph with eps = {eps:g}'
                             + (' (the classical loop: no encoding)' if eps == 0 else ''))


class DemoServer:
    """The page's web server (a thread); bind it before the run enters its private network."""

    def __init__(self, kind: str, controller: DemoController, state: DemoState, host='127.0.0.1',
                 port=DEFAULT_PORT):
        static = resources.files('spacecraft_nodes.live') / 'static'
        pages = {'/': f'{kind}.html', '/index.html': f'{kind}.html'}
        types = {'.html': 'text/html; charset=utf-8', '.js': 'text/javascript', '.css': 'text/css'}

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *_args):
                pass

            def _reply(self, code, body: bytes, ctype='application/json'):
                self.send_response(code)
                self.send_header('Content-Type', ctype)
                self.send_header('Content-Length', str(len(body)))
                self.send_header('Cache-Control', 'no-store')
                self.end_headers()
                self.wfile.write(body)

            def do_GET(self):
                path = self.path.split('?', 1)[0]
                if path == '/api/state':
                    return self._reply(200, json.dumps(state.snapshot(), allow_nan=False,
                                                       default=float).encode())
                name = pages.get(path) or (path[len('/static/'):] if path.startswith('/static/') else None)
                res = static / name if name and '/' not in name and not name.startswith('.') else None
                if res is None or not res.is_file():
                    return self._reply(404, b'{"error": "not found"}')
                self._reply(200, res.read_bytes(), types.get(Path(name).suffix, 'application/octet-stream'))

            def do_POST(self):
                if self.path != '/api/action':
                    return self._reply(404, b'{"error": "not found"}')
                try:
                    length = int(self.headers.get('Content-Length', '0'))
                    if not 0 < length <= 4096:
                        raise DemoError('the request body must be 1..4096 bytes of JSON')
                    body = json.loads(self.rfile.read(length))
                    out = controller.act(body)
                except (DemoError, ValueError) as exc:
                    return self._reply(400, json.dumps({'error': str(exc)}).encode())
                self._reply(200, json.dumps(out).encode())

        try:
            self.httpd = ThreadingHTTPServer((host, port), Handler)
        except OSError as exc:
            raise DemoError(f'cannot serve the demo page on {host}:{port} ({exc.strerror or exc})') from None
        self.httpd.daemon_threads = True
        self.url = f'http://{host}:{self.httpd.server_address[1]}/'
        self._thread = threading.Thread(target=self.httpd.serve_forever, name='demo-http', daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self.httpd.shutdown()
        self.httpd.server_close()


def _describe(kind: str, config: dict) -> str:
    if kind == 'sse':
        return f'{config["suite"]} sensors, secure estimator with M = 1'
    return f'encoding eps = {config["eps"]:g}' + (' (classical loop)' if config['eps'] == 0 else '')


def run_demo(kind: str, *, port: int = DEFAULT_PORT, in_process: bool = False, bag_root='bags',
             duration_s: float | None = None, log=None, on_ready=None, isolate=True, quit_event=None) -> int:
    """Serve the page and run the demo's graph (restarted on request) until it ends or Ctrl-C.

    ``on_ready(url)`` is called once the page is served, and setting ``quit_event`` (a
    ``threading.Event``) ends the demo like its natural end (the tests use both).  Returns the exit
    code of the last graph (0 when it ran to its end, 130 on Ctrl-C, 1 on a failure).
    """
    from spacecraft_nodes.core.sensors import sensor_suite
    from spacecraft_nodes.run.isolation import private_graph
    from spacecraft_nodes.run.orchestrator import run_scenario

    log = log or (lambda m: print(m, file=sys.stderr, flush=True))
    state = DemoState(kind)
    controller = DemoController(kind, state)
    server = DemoServer(kind, controller, state, port=port)
    log(f'[spacecraft] demo {kind}: open {server.url} in a browser (Ctrl-C ends the demo)')
    try:
        isolation = private_graph() if isolate else None
        if on_ready is not None:
            on_ready(server.url)
        stamp = time.strftime('%Y%m%d-%H%M%S')
        while True:
            scenario = demo_scenario(kind, controller.config, duration_s)
            state.reset(controller.config, f'graph {state.run_index + 1}: ' + _describe(kind, controller.config))
            pending = controller.startup_commands()
            feed = (SseFeed(state, pending, sensor_suite(scenario.plant.sensors), quit_event) if kind == 'sse'
                    else EncodingFeed(state, pending, scenario.sample_time_s, quit_event))
            controller.feed = feed
            bag = Path(bag_root) / f'demo_{kind}-{stamp}-{state.run_index}'
            result = run_scenario(scenario, bag, in_process=in_process, realtime=1.0, log=log, observer=feed,
                                  admit_only_run=isolation is not None and isolation.mode != 'netns')
            controller.feed = None
            log(f'[spacecraft] demo graph {state.run_index}: {result.ticks} ticks recorded in {bag}')
            if feed.restart_config is None or result.exit_code != 0 or feed.quit.is_set():
                with state.lock:
                    state.phase = 'ended'
                    state.message = ('the demo graph ended' + (f': {result.error}' if result.error else '')
                                     + '; restart `spacecraft demo` for a new one')
                return result.exit_code
    finally:
        server.stop()


def cmd_demo(args) -> int:
    if not 0 <= args.port <= 65535:
        print(f'error: --port must be 0..65535, got {args.port}', file=sys.stderr)
        return 2
    try:
        return run_demo(args.kind, port=args.port, in_process=args.in_process, bag_root=args.bag_root)
    except DemoError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2


def register(subparsers) -> None:
    p = subparsers.add_parser('demo', help="the report's interactive demos on the live graph, in the browser",
                              description="The report's two interactive demos on the real graph: the graph "
                                          'at real time and a local web page whose controls send live commands.')
    p.add_argument('kind', choices=['sse', 'encoding'],
                   help='sse: secure state estimation (pick the attacked sensor); encoding: nonlinear '
                        'encoding against the stealthy attack')
    p.add_argument('--port', type=int, default=DEFAULT_PORT, help=f'web page port (default {DEFAULT_PORT})')
    p.add_argument('--in-process', action='store_true', help='run every node in this process')
    p.add_argument('--bag-root', default='bags', metavar='DIR', help='where the demo graphs record (default bags/)')
    p.set_defaults(func=cmd_demo)
