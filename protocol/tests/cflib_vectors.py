"""Capture the CRTP packets the stock Python client (cflib 0.1.34) sends for a set of calls.

No radio is involved: cflib's service objects are built on a fake Crazyflie whose
`send_packet` records the packet header and payload. Each vector is printed as one JSON
line: {"name": ..., "header": <u8>, "data": "<hex>"}. `cflib_interop.rs` runs this
script and compares every vector with what `swarmdeck-protocol` encodes for the same
call; `cflib_vectors.jsonl` next to this file is a checked-in copy of the output.

This file drives cflib only through its public service classes; where a service needs a
connected Crazyflie it is given the minimum state (a TOC, a protocol version) by hand.
"""

import importlib.metadata
import json
import os
import sys
import time
import warnings

from cflib.crazyflie.commander import Commander
from cflib.crazyflie.high_level_commander import HighLevelCommander
from cflib.crazyflie.localization import Localization
from cflib.crazyflie.log import Log, LogConfig, LogTocElement
from cflib.crazyflie.param import Param, ParamTocElement
from cflib.crazyflie.platformservice import PlatformService
from cflib.crazyflie.supervisor import Supervisor
from cflib.crazyflie.toc import Toc
from cflib.crtp.crtpstack import CRTPPacket


class _Ignore:
    """Stands in for cflib's Caller objects and anything else the services only poke."""

    def __getattr__(self, name):
        return _Ignore()

    def __call__(self, *args, **kwargs):
        return _Ignore()


class _Platform:
    def __init__(self, version):
        self.version = version

    def get_protocol_version(self):
        return self.version


class FakeCrazyflie:
    """Records every packet instead of sending it."""

    def __init__(self, protocol_version=10):
        self.sent = []
        self.link = True
        self.platform = _Platform(protocol_version)
        self.incoming = _Ignore()
        self.disconnected = _Ignore()
        self.connection_requested = _Ignore()
        self.connected_ts = None

    def send_packet(self, pk, expected_reply=(), resend=False, timeout=0.2):
        self.sent.append((pk.header, bytes(pk.data)))

    def add_port_callback(self, *args):
        pass

    def remove_port_callback(self, *args):
        pass

    def is_connected(self):
        return True

    def is_called_by_incoming_handler_thread(self):
        return False


VECTORS = []


def capture(name, action, protocol_version=10, expect=1):
    """Run `action(cf)` on a fresh fake Crazyflie and record the packets it sent."""
    cf = FakeCrazyflie(protocol_version)
    action(cf)
    deadline = time.time() + 2.0
    while len(cf.sent) < expect and time.time() < deadline:
        time.sleep(0.005)  # the param service sends from its own thread
    if len(cf.sent) != expect:
        raise SystemExit(f'{name}: expected {expect} packets, cflib sent {len(cf.sent)}')
    for i, (header, data) in enumerate(cf.sent):
        suffix = '' if expect == 1 else f'#{i}'
        VECTORS.append({'name': name + suffix, 'header': header, 'data': data.hex()})


# --- commander, port 3 and 7 -----------------------------------------------------------------

def commander_vectors():
    c = lambda cf: Commander(cf)  # noqa: E731
    capture('rpyt', lambda cf: c(cf).send_setpoint(10.0, -5.0, 30.0, 40000))
    capture('rpyt_zero', lambda cf: c(cf).send_setpoint(0.0, 0.0, 0.0, 0))
    capture('stop', lambda cf: c(cf).send_stop_setpoint())
    capture('velocity_world', lambda cf: c(cf).send_velocity_world_setpoint(0.5, -0.25, 1.0, 45.0))
    capture('z_distance', lambda cf: c(cf).send_zdistance_setpoint(2.0, -3.0, 15.0, 0.75))
    capture('hover', lambda cf: c(cf).send_hover_setpoint(0.1, 0.2, -30.0, 0.5))
    capture('position', lambda cf: c(cf).send_position_setpoint(1.0, -2.0, 0.5, 90.0))
    capture('manual_angle', lambda cf: c(cf).send_setpoint_manual(5.0, 2.0, 10.0, 50.0, False))
    capture('manual_rate', lambda cf: c(cf).send_setpoint_manual(-20.0, 30.0, 0.0, 0.0, True))
    capture('notify_setpoint_stop', lambda cf: c(cf).send_notify_setpoint_stop(100))
    capture('full_state', lambda cf: c(cf).send_full_state_setpoint(
        [1.0, -0.5, 0.75], [0.1, 0.2, -0.3], [0.0, 0.0, 9.81],
        [0.0, 0.0, 0.38268343, 0.92387953], 0.5, -0.25, 1.0))
    # Quaternion compression: largest component x (negative), then a tie |y| = |w|.
    capture('full_state_quat_x', lambda cf: c(cf).send_full_state_setpoint(
        [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [-0.8, 0.36, 0.48, 0.0], 0.0, 0.0, 0.0))
    capture('full_state_quat_tie', lambda cf: c(cf).send_full_state_setpoint(
        [-32.0, 32.0, 0.001], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.1, -0.7, 0.1, 0.7], 0.0, 0.0, 0.0))
    # Protocol version 8 and older get the legacy ids with the yaw rate negated.
    capture('velocity_world_legacy',
            lambda cf: c(cf).send_velocity_world_setpoint(0.5, -0.25, 1.0, 45.0), 8)
    capture('z_distance_legacy',
            lambda cf: c(cf).send_zdistance_setpoint(2.0, -3.0, 15.0, 0.75), 8)
    capture('hover_legacy', lambda cf: c(cf).send_hover_setpoint(0.1, 0.2, -30.0, 0.5), 8)


# --- high-level commander, port 8 ------------------------------------------------------------

def high_level_vectors():
    h = lambda cf: HighLevelCommander(cf)  # noqa: E731
    capture('hl_takeoff', lambda cf: h(cf).takeoff(0.5, 2.0, group_mask=3, yaw=1.5))
    capture('hl_takeoff_current_yaw', lambda cf: h(cf).takeoff(1.0, 3.0, yaw=None))
    capture('hl_land', lambda cf: h(cf).land(0.0, 2.5, group_mask=1, yaw=-0.5))
    capture('hl_land_current_yaw', lambda cf: h(cf).land(0.05, 1.0, yaw=None))
    capture('hl_stop', lambda cf: h(cf).stop(group_mask=4))
    capture('hl_go_to', lambda cf: h(cf).go_to(1.0, 2.0, 0.5, 0.25, 3.0,
                                               relative=True, linear=False, group_mask=2))
    capture('hl_go_to_linear', lambda cf: h(cf).go_to(-1.0, 0.0, 1.0, 0.0, 1.5, linear=True))
    capture('hl_go_to_v1', lambda cf: h(cf).go_to(1.0, 2.0, 0.5, 0.25, 3.0, relative=True), 7)
    capture('hl_start_trajectory', lambda cf: h(cf).start_trajectory(
        5, 2.0, relative_position=True, relative_yaw=True, reversed=False, group_mask=1))
    capture('hl_start_trajectory_v1', lambda cf: h(cf).start_trajectory(
        5, 2.0, relative_position=True, reversed=True, group_mask=1), 9)
    capture('hl_define_trajectory', lambda cf: h(cf).define_trajectory(3, 132, 10, type=1))
    capture('hl_spiral', lambda cf: h(cf).spiral(3.14, 0.5, 1.0, 0.25, 4.0,
                                                 sideways=True, clockwise=False, group_mask=0))


# --- localization, port 6 --------------------------------------------------------------------

def localization_vectors():
    lo = lambda cf: Localization(cf)  # noqa: E731
    capture('ext_pos', lambda cf: lo(cf).send_extpos([1.5, -2.25, 0.125]))
    capture('ext_pose', lambda cf: lo(cf).send_extpose([0.5, 1.0, 1.5],
                                                       [0.0, 0.0, 0.38268343, 0.92387953]))
    capture('loc_emergency_stop', lambda cf: lo(cf).send_emergency_stop())
    capture('loc_emergency_stop_watchdog', lambda cf: lo(cf).send_emergency_stop_watchdog())


# --- supervisor, port 9, and platform, port 13 -------------------------------------------------

def supervisor_vectors():
    s = lambda cf: Supervisor(cf)  # noqa: E731
    capture('sup_arm', lambda cf: s(cf).send_arming_request(True), 12)
    capture('sup_disarm', lambda cf: s(cf).send_arming_request(False), 12)
    capture('sup_recover', lambda cf: s(cf).send_crash_recovery_request(), 12)
    capture('sup_emergency_stop', lambda cf: s(cf).send_emergency_stop(), 12)
    capture('sup_emergency_stop_watchdog', lambda cf: s(cf).send_emergency_stop_watchdog(), 12)
    capture('sup_read_bitfield', _read_bitfield, 12)
    # Protocol < 12: cflib falls back to the platform port (arming) and port 6 (stop).
    capture('sup_arm_legacy', lambda cf: s(cf).send_arming_request(True), 10)
    capture('sup_recover_legacy', lambda cf: s(cf).send_crash_recovery_request(), 10)
    capture('platform_info', _platform_info, expect=2)
    capture('platform_cont_wave', lambda cf: PlatformService(cf).set_continous_wave(True))
    capture('platform_notify_ok', lambda cf: PlatformService(cf).send_user_notification(True))
    capture('platform_notify_fail', lambda cf: PlatformService(cf).send_user_notification(False))


def _platform_info(cf):
    """cflib's connect sequence: a link-source probe, then the protocol version request."""
    service = PlatformService(cf)
    service.fetch_platform_informations(lambda: None)
    # The Crazyflie's answer to the probe, fed to the service as its port callback would.
    service._crt_service_callback(CRTPPacket(0xFD, b'Bitcraze Crazyflie'))


def _read_bitfield(cf):
    try:
        Supervisor(cf)._fetch_bitfield(timeout=0.01)  # sends, then times out: no reply
    except Exception:  # noqa: BLE001 - only the sent packet matters here
        pass


# --- param, port 2 ---------------------------------------------------------------------------

def _param(cf):
    p = Param(cf)
    p._connection_requested('fake://0')  # starts cflib's param updater thread
    p._initialized.set()  # as if the TOC and values had been fetched
    p._useV2 = True
    p.toc = Toc()
    p.toc.add_element(ParamTocElement(5, bytes([0x08]) + b'stabilizer\0estimator\0'))
    p.toc.add_element(ParamTocElement(300, bytes([0x06]) + b'pid\0kp\0'))
    p.toc.add_element(ParamTocElement(7, bytes([0x01]) + b'ring\0effect\0'))
    p.toc.add_element(ParamTocElement(8, bytes([0x0A]) + b'hlCommander\0groupmask\0'))
    return p


def param_vectors():
    capture('param_write_u8', lambda cf: _param(cf).set_value('stabilizer.estimator', 2))
    capture('param_write_f32', lambda cf: _param(cf).set_value('pid.kp', 1.5))
    capture('param_write_i16', lambda cf: _param(cf).set_value('ring.effect', -300))
    capture('param_write_u32', lambda cf: _param(cf).set_value('hlCommander.groupmask', 0x80000001))
    capture('param_read', lambda cf: _param(cf).request_param_update('pid.kp'))
    capture('param_set_by_name', lambda cf: _param(cf).set_value_raw('stabilizer.estimator', 0x08, 2))


# --- log, port 5 -----------------------------------------------------------------------------

def _log_config(cf):
    log = Log(cf)
    cf.log = log
    log._useV2 = True  # as after a TOC fetch from protocol version >= 4
    log.toc = Toc()
    log.toc.add_element(LogTocElement(7, bytes([0x07]) + b'stateEstimate\0x\0'))
    log.toc.add_element(LogTocElement(260, bytes([0x02]) + b'pm\0vbatMV\0'))
    config = LogConfig('telemetry', 100)
    config.add_variable('stateEstimate.x', 'float')
    config.add_variable('pm.vbatMV', 'FP16')
    log.add_config(config)
    return log, config


def _added(cf):
    config = _log_config(cf)[1]
    config.added = True  # as if the Crazyflie had acknowledged CREATE_BLOCK
    return config


def log_vectors():
    capture('log_create_block', lambda cf: _log_config(cf)[1].create())
    capture('log_start_block', lambda cf: _added(cf).start())
    capture('log_stop_block', lambda cf: _added(cf).stop())
    capture('log_delete_block', lambda cf: _added(cf).delete())
    capture('log_reset', lambda cf: _log_config(cf)[0].reset())


def main():
    warnings.simplefilter('ignore')  # cflib warns about the legacy calls on purpose
    commander_vectors()
    high_level_vectors()
    localization_vectors()
    supervisor_vectors()
    param_vectors()
    log_vectors()
    version = importlib.metadata.version('cflib')
    print(json.dumps({'name': 'cflib_version', 'header': 0, 'data': version.encode().hex()}))
    for v in VECTORS:
        print(json.dumps(v))
    sys.stdout.flush()
    os._exit(0)  # the param updater threads are still waiting for replies


if __name__ == '__main__':
    main()
