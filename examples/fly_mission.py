#!/usr/bin/env python3
"""Fly a mission through the Swarmdeck API with nothing but Python's standard library.

    swarmdeck &                      # or: cargo xtask run
    python3 examples/fly_mission.py  # --url http://127.0.0.1:8080 --token TOKEN

Takes off every drone, flies drone 0 around a square, moves the others as a formation,
and lands them all. Works against a real-time server and a lock-stepped one
(`swarmdeck --pace lockstep`, where it advances flight time itself).
"""

import argparse
import json
import sys
import time
import urllib.error
import urllib.request


class Api:
    def __init__(self, url, token=None):
        self.url = url.rstrip("/") + "/api/v1"
        self.token = token
        self.lockstep = False

    def call(self, method, path, body=None):
        data = None if body is None else json.dumps(body).encode()
        req = urllib.request.Request(self.url + path, data=data, method=method)
        req.add_header("Content-Type", "application/json")
        if self.token:
            req.add_header("Authorization", "Bearer " + self.token)
        try:
            with urllib.request.urlopen(req, timeout=30) as r:
                return json.loads(r.read() or b"null")
        except urllib.error.HTTPError as e:
            err = json.loads(e.read() or b"{}")
            raise SystemExit(f"{method} {path}: {e.code} {err.get('code')}: {err.get('message')}")

    def wait(self, seconds):
        """Lets `seconds` of flight time pass."""
        if self.lockstep:
            self.call("POST", "/sim/step", {"seconds": seconds})
        else:
            time.sleep(seconds)

    def until(self, what, check, timeout_s=30.0):
        waited = 0.0
        while waited < timeout_s:
            drones = self.call("GET", "/drones")
            if check(drones):
                return drones
            self.wait(0.25)
            waited += 0.25
        raise SystemExit(f"timed out waiting for {what}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--url", default="http://127.0.0.1:8080")
    ap.add_argument("--token")
    args = ap.parse_args()
    api = Api(args.url, args.token)
    health = api.call("GET", "/health")
    api.lockstep = health.get("pace") == "lockstep"
    print(f"server {health['version']}: {health['drones']} drones, {health['pace']}")

    api.wait(0.5)
    api.call("POST", "/swarm/commands", {"type": "takeoff", "height_m": 0.6})
    drones = api.until("take-off", lambda ds: all(d["status"] == "flying" for d in ds))
    print("all up:", ", ".join(f"{d['name']} z={d['position_m'][2]:.2f}" for d in drones))

    x, y, _ = drones[0]["position_m"]
    square = [[x + 0.5, y, 0.8], [x + 0.5, y + 0.5, 0.8], [x, y + 0.5, 0.8], [x, y, 0.6]]
    api.call("POST", "/drones/0/commands", {"type": "waypoints", "waypoints": square, "speed_m_s": 0.8})
    others = [d["id"] for d in drones[1:]]
    if others:
        cx = sum(d["position_m"][0] for d in drones[1:]) / len(others)
        cy = sum(d["position_m"][1] for d in drones[1:]) / len(others)
        api.call("POST", "/swarm/commands",
                 {"type": "goto", "position_m": [cx, cy + 0.3, 1.0], "drones": others})
    api.until("the mission", lambda ds: ds[0]["activity"] == "hover" and
              all(d["activity"] == "hover" for d in ds))
    events = api.call("GET", "/events")
    reached = sum(1 for e in events if e["kind"] == "waypoint_reached" and e.get("drone") == 0)
    print(f"drone 0 reached {reached} of {len(square)} waypoints")

    # The server refuses what the geofence does not allow.
    req = urllib.request.Request(api.url + "/drones/0/commands", method="POST",
                                 headers={"Content-Type": "application/json"},
                                 data=json.dumps({"type": "goto", "position_m": [50, 0, 1]}).encode())
    if api.token:
        req.add_header("Authorization", "Bearer " + api.token)
    try:
        urllib.request.urlopen(req, timeout=30)
        raise SystemExit("a goto outside the geofence was accepted")
    except urllib.error.HTTPError as e:
        print(f"outside the geofence: refused ({e.code} {json.loads(e.read())['code']})")

    api.call("POST", "/swarm/commands", {"type": "land"})
    api.until("landing", lambda ds: all(d["status"] in ("landed", "idle") for d in ds))
    print("mission complete: all landed")
    return 0 if reached == len(square) else 1


if __name__ == "__main__":
    sys.exit(main())
