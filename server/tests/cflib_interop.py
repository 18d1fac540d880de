"""Fly a `swarmdeck sim --crtp-udp` drone with the stock Python client (cflib 0.1.34).

Usage: cflib_interop.py URI

Uses cflib's public API only: scan, connect (which downloads the log and param TOCs), a
log block of `stateEstimate.z`, a parameter read and write, and a high-level take-off to
0.5 m and landing. Prints one JSON object on stdout with what it saw; `cflib_interop.rs`
checks it. Every wait is bounded; an exception is reported in the JSON ("error").
"""

import importlib.metadata
import json
import sys
import threading
import time
import traceback

import cflib.crtp
from cflib.crazyflie import Crazyflie
from cflib.crazyflie.log import LogConfig
from cflib.crazyflie.syncCrazyflie import SyncCrazyflie

PARAM = "sm.takeoffSpeed"
NEW_VALUE = 0.4
TAKEOFF_HEIGHT_M = 0.5
TAKEOFF_S = 2.0
HOVER_S = 5.0
LAND_S = 2.0
SETTLE_S = 6.0


def wait_for(predicate, timeout_s, step_s=0.05):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(step_s)
    return predicate()


def main(uri):
    out = {"cflib": importlib.metadata.version("cflib"), "uri": uri}
    cflib.crtp.init_drivers()
    port = int(uri.rsplit(":", 1)[1])
    if 19850 <= port <= 19859:
        out["scan"] = [u for u, _ in cflib.crtp.scan_interfaces()]
    samples = []
    lock = threading.Lock()
    try:
        cf = Crazyflie(rw_cache=None)
        with SyncCrazyflie(uri, cf=cf) as scf:
            out["connected"] = True
            out["log_toc"] = len(cf.log.toc.toc)
            out["log_toc_vars"] = sum(len(g) for g in cf.log.toc.toc.values())
            out["param_toc_vars"] = sum(len(g) for g in cf.param.toc.toc.values())
            out["protocol_version"] = cf.platform.get_protocol_version()
            out["params_updated"] = wait_for(lambda: cf.param.is_updated, 10.0)

            before = float(cf.param.get_value(PARAM))
            read_back = []
            got_value = threading.Event()

            def on_param(_name, value):
                read_back.append(float(value))
                got_value.set()

            group, name = PARAM.split(".")
            cf.param.add_update_callback(group=group, name=name, cb=on_param)
            # set_value only queues the write; cflib's stored value changes with the echo.
            cf.param.set_value(PARAM, NEW_VALUE)
            echoed = wait_for(
                lambda: abs(float(cf.param.get_value(PARAM)) - NEW_VALUE) < 1e-6, 5.0
            )
            # Then a fresh read from the drone.
            got_value.clear()
            cf.param.request_param_update(PARAM)
            got_value.wait(5.0)
            out["param"] = {
                "name": PARAM,
                "before": before,
                "set": NEW_VALUE,
                "echoed": echoed,
                "after": read_back[-1] if read_back else None,
            }

            conf = LogConfig(name="z", period_in_ms=50)
            conf.add_variable("stateEstimate.z", "float")
            t0 = time.monotonic()

            def on_data(timestamp, data, _conf):
                with lock:
                    samples.append((time.monotonic() - t0, timestamp, data["stateEstimate.z"]))

            conf.data_received_cb.add_callback(on_data)
            cf.log.add_config(conf)
            conf.start()
            out["log_started"] = wait_for(lambda: len(samples) >= 3, 5.0)
            with lock:
                out["z_ground"] = samples[-1][2] if samples else None

            hlc = cf.high_level_commander
            hlc.takeoff(TAKEOFF_HEIGHT_M, TAKEOFF_S)
            t_takeoff = time.monotonic() - t0
            time.sleep(TAKEOFF_S + HOVER_S)
            t_land = time.monotonic() - t0
            hlc.land(0.0, LAND_S)
            time.sleep(LAND_S + SETTLE_S)
            t_end = time.monotonic() - t0
            conf.stop()

            with lock:
                hover = [z for (t, _, z) in samples if t_takeoff + TAKEOFF_S + 1.0 <= t <= t_land]
                during = [z for (t, _, z) in samples if t_takeoff <= t <= t_land]
                final = [z for (t, _, z) in samples if t >= t_end - 1.0]
                stamps = [ts for (_, ts, _) in samples]
            out["samples"] = len(samples)
            out["z_max"] = max(during) if during else None
            out["z_hover_mean"] = sum(hover) / len(hover) if hover else None
            out["z_final"] = final[-1] if final else None
            out["timestamps_increase"] = all(b > a for a, b in zip(stamps, stamps[1:]))
            span_s = (stamps[-1] - stamps[0]) / 1000.0 if len(stamps) > 1 else 0.0
            out["log_rate_hz"] = (len(stamps) - 1) / span_s if span_s > 0 else None
    except Exception as e:  # reported, not raised: the Rust side prints it
        out["error"] = "%s: %s" % (type(e).__name__, e)
        out["traceback"] = traceback.format_exc()
    print(json.dumps(out))
    sys.stdout.flush()


if __name__ == "__main__":
    main(sys.argv[1])
