"""Drive the stock PC client (cfclient from PyPI) against `swarmdeck sim --crtp-udp`.

Usage: cfclient_interop.py URI

Runs cfclient's own main window (`cfclient.ui.main.MainUI`, with every tab it ships) on Qt's
offscreen platform and uses it as a person would: opens every tab from View > Tabs, picks URI
from the interface list its start-up scan filled (or opens URI directly when the scan cannot
see that port), waits for the connection and the parameters, shows each tab in turn, plots
every log configuration cfclient ships (Plotter tab), then on the flight tab presses
"Take off", watches the height cfclient logs rise, reads what the tab shows, presses "Land"
and disconnects. Prints one line `CFCLIENT_REPORT {json}` on stdout with what it saw;
`cfclient_interop.rs` checks it.

Failures are collected, not hidden: every log record of level WARNING or above (cfclient and
cflib log a variable missing from the TOC as a warning), every uncaught exception (in Qt
slots, in threads), and every message box cfclient tried to open (replaced by a recorder so
that a modal dialog cannot block the offscreen run). Only the records in `EXPECTED` are set
aside, each for a stated reason that has nothing to do with the drone. Every wait is bounded.
"""

import os
import sys
import tempfile

# Before cfclient is imported: its config folder is computed at import time; a fresh one per
# run keeps a user's settings (and an earlier run's) out of the test.
os.environ["QT_QPA_PLATFORM"] = "offscreen"
os.environ["XDG_CONFIG_HOME"] = tempfile.mkdtemp(prefix="cfclient-test-")
# cfclient's firmware-update dialog asks GitHub for releases when the window opens: send that
# to a closed loopback port instead, so that the test makes no traffic off this machine.
for _var in ("https_proxy", "HTTPS_PROXY", "http_proxy", "HTTP_PROXY"):
    os.environ[_var] = "http://127.0.0.1:9"
for _var in ("no_proxy", "NO_PROXY"):
    os.environ.pop(_var, None)

import importlib.metadata  # noqa: E402
import json  # noqa: E402
import logging  # noqa: E402
import threading  # noqa: E402
import time  # noqa: E402
import traceback  # noqa: E402

# (logger, message) pairs that are not the drone's doing, and why.
EXPECTED = {
    ("cfclient.ui.dialogs.bootloader", "Failed to make web request to get firmware-release"):
        "the test sends cfclient's release check to a closed port (no network)",
    ("cfclient.ui.dialogs.bootloader", "Failed to parse firmware-releases in web request"):
        "follows from the blocked release check",
    ("vispy", "QOpenGLWidget is not supported on this platform."):
        "Qt's offscreen platform has no OpenGL (the Lighthouse and Loco 3-D views)",
}

OUT = {"uri": None, "problems": [], "expected": [], "qt_messages": []}


def problem(kind, text):
    OUT["problems"].append({"kind": kind, "text": text})


class Recorder(logging.Handler):
    def emit(self, record):
        text = record.getMessage()
        why = EXPECTED.get((record.name, text))
        if why is not None and not record.exc_info:
            OUT["expected"].append({"logger": record.name, "text": text, "why": why})
            return
        if record.exc_info:
            text += "\n" + "".join(traceback.format_exception(*record.exc_info))
        problem("log " + record.levelname + " " + record.name, text)


logging.basicConfig(level=logging.INFO, stream=sys.stderr)
logging.getLogger().addHandler(Recorder(level=logging.WARNING))


def on_exception(kind, exc_info):
    problem(kind, "".join(traceback.format_exception(*exc_info)))


sys.excepthook = lambda *exc_info: on_exception("uncaught exception", exc_info)
threading.excepthook = lambda a: on_exception(
    "exception in thread " + str(a.thread.name if a.thread else "?"),
    (a.exc_type, a.exc_value, a.exc_traceback),
)

from PyQt6 import QtCore, QtWidgets  # noqa: E402


def on_qt_message(mode, _context, message):
    """Qt's own messages: kept with where they came from; critical and fatal ones fail."""
    where = "".join(traceback.format_stack(limit=10)[:-1])
    OUT["qt_messages"].append({"mode": mode.name, "text": message, "stack": where})
    if mode in (QtCore.QtMsgType.QtCriticalMsg, QtCore.QtMsgType.QtFatalMsg):
        problem("qt " + mode.name, message + "\n" + where)


QtCore.qInstallMessageHandler(on_qt_message)


def record_dialog(name):
    def show(*args, **_kwargs):
        problem("message box " + name, " | ".join(a for a in args if isinstance(a, str)))
        return QtWidgets.QMessageBox.StandardButton.Ok

    return show


for _name in ("about", "critical", "warning", "information", "question"):
    setattr(QtWidgets.QMessageBox, _name, staticmethod(record_dialog(_name)))

APP = QtWidgets.QApplication([sys.argv[0]])

import cfclient  # noqa: E402
import cfclient.ui.pluginhelper  # noqa: E402
from cfclient.ui.main import MainUI  # noqa: E402

TAKEOFF_RISE_M = 0.3
TAKEOFF_WAIT_S = 6.0
LAND_WAIT_S = 8.0
PLOT_WAIT_S = 2.0


def pump(seconds):
    end = time.monotonic() + seconds
    while True:
        APP.processEvents(QtCore.QEventLoop.ProcessEventsFlag.AllEvents, 20)
        if time.monotonic() >= end:
            return
        time.sleep(0.005)


def wait_for(predicate, timeout_s):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if predicate():
            return True
        pump(0.02)
    return bool(predicate())


def flight_readout(tab):
    """What the flight tab shows: the estimate labels, thrust, motor bars, supervisor."""
    return {
        "x": tab.estimateX.text(),
        "y": tab.estimateY.text(),
        "z": tab.estimateZ.text(),
        "roll": tab.estimateRoll.text(),
        "pitch": tab.estimatePitch.text(),
        "yaw": tab.estimateYaw.text(),
        "thrust": tab.estimateThrust.text(),
        "motors": [b.value() for b in (tab.actualM1, tab.actualM2, tab.actualM3, tab.actualM4)],
        "supervisor": tab._supervisor_state.text(),
        "arm_button": tab.armButton.text(),
        "commander_enabled": tab.commanderBox.isEnabled(),
        "commander_tooltip": tab.commanderBox.toolTip(),
    }


def plot_every_config(window, plot_tab):
    """Selects each log configuration in the Plotter tab, as a person picks them from its
    list; returns, per configuration, the variables it asked for and a sample that came."""
    window.tab_widget.setCurrentWidget(plot_tab)
    selector = plot_tab.dataSelector
    seen = {}
    for i in range(selector.count()):
        config = plot_tab._model.get_config(i)
        got = {}
        config.data_received_cb.add_callback(lambda _ts, data, _conf, got=got: got.update(data))
        selector.setCurrentIndex(i)
        wait_for(lambda config=config, got=got: len(got) >= len(config.variables), PLOT_WAIT_S)
        seen[config.name] = {
            "asked": sorted(v.name for v in config.variables),
            "sample": {k: float(v) for k, v in got.items()},
        }
    return seen


def main(uri):
    OUT["uri"] = uri
    for package in ("cfclient", "cflib", "PyQt6"):
        OUT[package] = importlib.metadata.version(package)
    window = MainUI()
    # vispy (the 3-D views) routes Qt's messages to its logger; take them back.
    QtCore.qInstallMessageHandler(on_qt_message)
    window.show()
    tabs = window.loaded_tab_toolboxes
    OUT["tabs"] = sorted(tabs)
    # View > Tabs: open every tab, so that each one is shown, not only built.
    for action in window.tabs_menu_item.actions():
        if not action.isChecked():
            action.trigger()
    OUT["open_tabs"] = window.tab_widget.count()
    pump(0.2)

    # The start-up scan fills the interface list; pick the simulator there when it is listed.
    wait_for(lambda: window.interfaceCombo.count() > 1, 5.0)
    listed = [window.interfaceCombo.itemText(i) for i in range(window.interfaceCombo.count())]
    OUT["scan_listed"] = listed
    if uri in listed:
        window.interfaceCombo.setCurrentText(uri)
        window.connectButton.click()
        OUT["connected_via"] = "scan"
    else:
        window.cf.open_link(uri)
        OUT["connected_via"] = "open_link"

    cf = window.cf
    OUT["connected"] = wait_for(cf.is_connected, 15.0)
    OUT["params_updated"] = wait_for(lambda: cf.param.is_updated, 15.0)
    OUT["window_title"] = window.windowTitle()
    OUT["log_toc_vars"] = sum(len(g) for g in cf.log.toc.toc.values())
    OUT["param_toc_vars"] = sum(len(g) for g in cf.param.toc.toc.values())

    # Show each tab in turn, so that the ones that only work while visible do.
    for i in range(window.tab_widget.count()):
        window.tab_widget.setCurrentIndex(i)
        pump(0.2)
    OUT["plots"] = plot_every_config(window, tabs["Plotter"])

    flight = tabs["Flight Control"]
    window.tab_widget.setCurrentWidget(flight)
    OUT["commander_enabled"] = wait_for(
        lambda: flight.commanderBox.isEnabled() and flight.commanderTakeOffButton.isEnabled(),
        5.0,
    )
    pump(0.5)
    OUT["before"] = flight_readout(flight)
    OUT["battery_v"] = window._aff_volts.text()

    pose_logger = cfclient.ui.pluginhelper.pose_logger

    def z():
        return float(pose_logger.position[2])

    z0 = z()
    OUT["z_before_m"] = z0
    flight.commanderTakeOffButton.click()
    heights = []

    def risen():
        heights.append(z())
        return heights[-1] > z0 + TAKEOFF_RISE_M

    OUT["rose"] = wait_for(risen, TAKEOFF_WAIT_S)
    pump(1.0)
    OUT["flying"] = flight_readout(flight)
    OUT["z_flying_m"] = z()
    OUT["z_max_m"] = max(heights + [z()])

    flight.commanderLandButton.click()
    OUT["landed"] = wait_for(lambda: z() < z0 + 0.05 and not flight._is_flying(), LAND_WAIT_S)
    pump(0.5)
    OUT["after"] = flight_readout(flight)
    OUT["z_after_m"] = z()

    window.connectButton.click()
    OUT["disconnected"] = wait_for(lambda: not cf.is_connected(), 5.0)
    pump(0.3)
    window.close()
    pump(0.1)


if __name__ == "__main__":
    try:
        main(sys.argv[1])
    except Exception:  # noqa: BLE001 - reported in the JSON; the Rust test fails on it
        problem("script", traceback.format_exc())
    sys.stdout.write("CFCLIENT_REPORT " + json.dumps(OUT) + "\n")
    sys.stdout.flush()
    # cfclient leaves threads (scanner, input readers, downloads) running: end without them.
    os._exit(0)
