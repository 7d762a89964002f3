#!/usr/bin/env python3
"""Drive a Vibrolab server from a script: the core flow of docs/scripting.md.

Signs in with an API token, lists the sessions you can see, uploads a capture
into a new study/subject/session/stream (a generated one unless --capture is
given), downloads the stream as NPY and CSV, asks for its spectrum and its
hand-arm exposure, and prints the exposure summary.

Needs only the Python standard library and numpy. Plots only with --plot and
only if matplotlib is installed (it draws to a PNG file, no display, no network).

    export VIBROLAB_URL=http://127.0.0.1:8080
    export VIBROLAB_TOKEN=...        # vibrolab token create admin  (or Settings → Tokens)
    python3 examples/python/exposure_walkthrough.py [--capture FILE] [--exposure-hours 2]
"""

import argparse
import io
import json
import math
import os
import sys
import time
import urllib.error
import urllib.parse
import urllib.request

import numpy as np


class ApiError(Exception):
    """A problem+json answer of the server: status, code, the field it names, detail."""

    def __init__(self, status, problem):
        self.status = status
        self.problem = problem
        field = problem.get("field")
        where = f" (field {field})" if field else ""
        super().__init__(f"HTTP {status} {problem.get('code', '')}{where}: {problem.get('detail', problem)}")


class Vibrolab:
    """A minimal client: every call sends `Authorization: Bearer TOKEN`."""

    def __init__(self, base_url, token):
        self.base = base_url.rstrip("/")
        self.token = token

    def request(self, method, path, query=None, body=None, content_type=None):
        url = f"{self.base}/api/v1{path}"
        if query:
            url += "?" + urllib.parse.urlencode(query)
        headers = {"Authorization": f"Bearer {self.token}"}
        data = None
        if body is not None:
            if isinstance(body, (bytes, bytearray)):
                data = bytes(body)
                headers["Content-Type"] = content_type or "application/octet-stream"
            else:
                data = json.dumps(body).encode()
                headers["Content-Type"] = "application/json"
        req = urllib.request.Request(url, data=data, method=method, headers=headers)
        try:
            with urllib.request.urlopen(req, timeout=120) as response:
                return response.read(), response.headers.get("Content-Type", "")
        except urllib.error.HTTPError as e:
            raw = e.read()
            try:
                problem = json.loads(raw)
            except ValueError:
                problem = {"detail": raw.decode(errors="replace")}
            raise ApiError(e.code, problem) from None

    def json(self, method, path, query=None, body=None):
        raw, _ = self.request(method, path, query, body)
        return json.loads(raw) if raw else None

    def get(self, path, **query):
        return self.json("GET", path, query or None)

    def post(self, path, body):
        return self.json("POST", path, body=body)


def generated_capture(rate_hz=400.0, duration_s=20.0, freq_hz=31.5, rms_m_s2=3.0):
    """A CSV capture with unit-suffixed headers: a sine of `rms_m_s2` r.m.s. at
    `freq_hz` on x, a smaller one at twice that on y, gravity plus a little on z."""
    t = np.arange(int(rate_hz * duration_s)) / rate_hz
    amp = rms_m_s2 * math.sqrt(2.0)
    x = amp * np.sin(2 * np.pi * freq_hz * t)
    y = 0.3 * amp * np.sin(2 * np.pi * 2 * freq_hz * t)
    z = 9.80665 + 0.1 * amp * np.cos(2 * np.pi * freq_hz * t)
    out = io.StringIO()
    out.write("t_s,x_m_s2,y_m_s2,z_m_s2\n")
    for row in zip(t, x, y, z):
        out.write("%.6f,%.6f,%.6f,%.6f\n" % row)
    return out.getvalue().encode()


def parse_args():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--url", default=os.environ.get("VIBROLAB_URL", "http://127.0.0.1:8080"),
                   help="server base URL (env VIBROLAB_URL)")
    p.add_argument("--token", default=os.environ.get("VIBROLAB_TOKEN"),
                   help="API token (env VIBROLAB_TOKEN)")
    p.add_argument("--capture", help="a capture file to upload (Serial Monitor log, sketch output, CSV); "
                                     "default: a generated 31.5 Hz test signal")
    p.add_argument("--sample-rate", type=float, default=400.0,
                   help="nominal sample rate of the new stream (Hz)")
    p.add_argument("--exposure-hours", type=float, default=2.0, help="daily exposure time (h)")
    p.add_argument("--out", default=".", help="folder for samples.npy and samples.csv")
    p.add_argument("--plot", help="also draw the spectrum to this PNG (needs matplotlib)")
    args = p.parse_args()
    if not args.token:
        p.error("no token: set VIBROLAB_TOKEN or pass --token")
    return args


def main():
    args = parse_args()
    api = Vibrolab(args.url, args.token)

    me = api.get("/me")
    print(f"signed in as {me.get('username')} ({me.get('role')})")

    sessions = api.get("/sessions", limit=20)
    print(f"{sessions['total']} session(s) visible; newest first:")
    for s in sessions["items"]:
        print(f"  session {s['id']}: {s.get('activity')} {s.get('condition') or ''} started {s.get('started_at')}")

    # A place for the upload: study → subject → session → stream (design.md, "The core flow").
    stamp = time.strftime("%Y-%m-%d %H:%M:%S")
    study = api.post("/studies", {"name": f"Scripting example {stamp} ({os.getpid()})"})
    subject = api.post("/subjects", {"study_id": study["id"], "code": "S1"})
    session = api.post("/sessions", {"subject_id": subject["id"], "activity": "drill", "condition": "empty"})
    stream = api.post(f"/sessions/{session['id']}/streams",
                      {"placement": "handle", "sample_rate_hz": args.sample_rate})
    if args.capture:
        with open(args.capture, "rb") as f:
            capture = f.read()
    else:
        capture = generated_capture(rate_hz=args.sample_rate)
    raw, _ = api.request("POST", f"/streams/{stream['id']}/samples", {"format": "auto"},
                         capture, "text/plain")
    upload = json.loads(raw)
    print(f"uploaded to stream {stream['id']} (session {session['id']}): "
          f"{upload['accepted']} samples accepted, {len(upload['rejected'])} line(s) rejected, "
          f"format {upload.get('format')}, {upload['sample_rate_hz']:.1f} Hz, {upload['duration_s']:.2f} s")
    for r in upload["rejected"][:5]:
        print(f"  rejected line {r['line']}: {r['reason']}")

    # Downloads: NPY is float64 (n, 4) = t_s, x, y, z in m/s²; CSV has the same columns.
    os.makedirs(args.out, exist_ok=True)
    npy, _ = api.request("GET", f"/streams/{stream['id']}/samples", {"format": "npy"})
    samples = np.load(io.BytesIO(npy))
    with open(os.path.join(args.out, "samples.npy"), "wb") as f:
        f.write(npy)
    csv, _ = api.request("GET", f"/streams/{stream['id']}/samples", {"format": "csv"})
    with open(os.path.join(args.out, "samples.csv"), "wb") as f:
        f.write(csv)
    from_csv = np.loadtxt(io.StringIO(csv.decode()), delimiter=",", skiprows=1, ndmin=2)
    agree = from_csv.shape == samples.shape and np.allclose(from_csv, samples, rtol=1e-6, atol=1e-6)
    print(f"downloaded {samples.shape[0]} samples as NPY {samples.shape} and CSV {from_csv.shape}; "
          f"they {'agree' if agree else 'DIFFER'}")
    rms = np.sqrt(np.mean((samples[:, 1:] - samples[:, 1:].mean(axis=0)) ** 2, axis=0))
    print("unweighted r.m.s. (mean removed, numpy): x %.4f  y %.4f  z %.4f m/s²" % tuple(rms))

    spectrum = api.get(f"/streams/{stream['id']}/spectrum", peaks=3)
    print(f"spectrum: Welch, {spectrum['segments']} segment(s) of {spectrum['segment_len']}, "
          f"df = {spectrum['df_hz']:.4f} Hz")
    for axis in ("x", "y", "z"):
        peaks = spectrum[axis]["peaks"]
        if peaks:
            top = max(peaks, key=lambda pk: pk["value"])
            print(f"  {axis}: highest peak at {top['frequency_hz']:.2f} Hz")

    exposure = api.get(f"/streams/{stream['id']}/exposure", kind="hand-arm",
                       exposure_hours=args.exposure_hours)
    daily = exposure["daily"]
    print(f"exposure (hand-arm, {daily['exposure_h']:g} h/day) of stream {stream['id']}:")
    for axis in ("x", "y", "z"):
        a = exposure["axes"][axis]
        print(f"  {axis}: weighted r.m.s. {a['weighted_rms_m_s2']:.6f} m/s² ({a['weighting']})")
    print(f"  a_hv:   {exposure['a_hv_m_s2']:.6f} m/s²")
    print(f"  A(8):   {daily['a8_m_s2']:.6f} m/s²")
    print(f"  points: {daily['points']:.1f}")
    print(f"  status: {daily['status']}")
    for w in exposure.get("warnings", []):
        print(f"  warning {w['code']}: {w['message']}")

    if args.plot:
        try:
            import matplotlib
            matplotlib.use("Agg")  # files only: no display needed
            import matplotlib.pyplot as plt
        except ImportError:
            print("--plot: matplotlib is not installed; no plot drawn")
        else:
            fig, ax = plt.subplots()
            for axis in ("x", "y", "z"):
                ax.semilogy(spectrum[axis]["frequency_hz"], spectrum[axis]["psd_m2_s4_hz"], label=axis)
            ax.set_xlabel("frequency (Hz)")
            ax.set_ylabel("PSD ((m/s²)²/Hz)")
            ax.legend()
            fig.savefig(args.plot, dpi=100)
            print(f"spectrum plotted to {args.plot}")
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except ApiError as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(1)
    except urllib.error.URLError as e:
        print(f"error: cannot reach the server: {e.reason}", file=sys.stderr)
        sys.exit(2)
