#!/usr/bin/python3
"""noiseawareae on a real V4L2 driver: runs inside the vivid test guest.

Usage: vivid_check.py [CASE]...   CASE: control, missing-control, out-of-range,
                                  wrong-type (default: all)

vivid has no exposure control, so its `brightness` (0..255, an offset that
really changes the generated picture) stands in for exposure through the
element's control-ID override, at EXPOSURE_UNIT_US per code; `gain` (0..255)
is V4L2_CID_GAIN at the element's default 0.1 dB per code.  Control values
are read back with v4l2-ctl, i.e. a second open of the device, independent of
the element.  Exits 0 when every check of every case holds.
"""
import re
import subprocess
import sys
import time

import gi

gi.require_version("Gst", "1.0")
from gi.repository import Gst  # noqa: E402

CID_BRIGHTNESS = 0x00980900
CID_GAIN = 0x00980913
CID_EXPOSURE_ABSOLUTE = 0x009A0902  # vivid lacks it
EXPOSURE_UNIT_US = 100.0  # exposure-unit-us: one brightness code
GAIN_DB_PER_UNIT = 0.1  # the element's gain-db-per-unit default
CAPS = "video/x-raw,format=YUY2,width=320,height=180,framerate=30/1"
PIPELINE_TIMEOUT_S = 60.0

failures = []


def check(ok, what):
    print(("ok: " if ok else "FAILED: ") + what)
    if not ok:
        failures.append(what)
    return ok


def ctl_get(dev, names):
    out = subprocess.run(["v4l2-ctl", "-d", dev, "--get-ctrl=" + ",".join(names)],
                         capture_output=True, text=True, check=True).stdout
    values = dict(re.findall(r"^(\w+): (-?\d+)\b", out, re.M))
    return {n: int(values[n]) for n in names if n in values}


def ctl_set(dev, **values):
    arg = ",".join("%s=%d" % kv for kv in values.items())
    subprocess.run(["v4l2-ctl", "-d", dev, "--set-ctrl=" + arg], check=True)


def element_fields(structure):
    return {structure.nth_field_name(i): structure.get_value(structure.nth_field_name(i))
            for i in range(structure.n_fields())}


def run_pipeline(dev, props, frames, on_frame=None, caps=CAPS, on_buffer=None, source=None):
    """Runs v4l2src ! noiseawareae ! fakesink to EOS.  Returns (frame
    messages, event messages, warnings, errors, reached EOS).  on_buffer(buffer)
    is called from a probe on the element's source pad (streaming thread).
    source: another source description (then dev and frames are unused)."""
    if source is None:
        source = "v4l2src device=%s num-buffers=%d" % (dev, frames)
    desc = "%s ! %s ! noiseawareae name=nae %s ! fakesink" % (source, caps, props)
    print("pipeline: " + desc)
    pipeline = Gst.parse_launch(desc)
    if on_buffer is not None:
        def probe(_pad, info):
            on_buffer(info.get_buffer())
            return Gst.PadProbeReturn.OK
        pipeline.get_by_name("nae").get_static_pad("src").add_probe(Gst.PadProbeType.BUFFER, probe)
    bus = pipeline.get_bus()
    msgs, events, warnings, errors = [], [], [], []
    eos = False
    t0 = time.monotonic()
    pipeline.set_state(Gst.State.PLAYING)
    while time.monotonic() - t0 < PIPELINE_TIMEOUT_S:
        m = bus.timed_pop(100 * Gst.MSECOND)
        if m is None:
            continue
        if m.type == Gst.MessageType.EOS:
            eos = True
            break
        if m.type == Gst.MessageType.ERROR:
            err, dbg = m.parse_error()
            errors.append("%s: %s (%s)" % (m.src.get_name(), err.message, dbg))
            break
        if m.type == Gst.MessageType.WARNING:
            err, _ = m.parse_warning()
            warnings.append("%s: %s" % (m.src.get_name(), err.message))
        if m.type == Gst.MessageType.ELEMENT and m.src.get_name() == "nae":
            s = m.get_structure()
            if s.get_name() == "noiseawareae":
                msgs.append(element_fields(s))
                if on_frame:
                    on_frame(msgs, events)
            else:
                events.append((s.get_name(), element_fields(s)))
    pipeline.set_state(Gst.State.NULL)
    print("pipeline: %d frame messages, %d events, %d warnings, %d errors, EOS %s, %.1f s"
          % (len(msgs), len(events), len(warnings), len(errors), eos, time.monotonic() - t0))
    for w in warnings:
        print("  warning: " + w)
    for e in errors:
        print("  error: " + e)
    print_trace(msgs)
    for name, f in events:
        print("  %s at exposure %.0f us, gain %.1f dB, score %.3f, %d evaluations"
              % (name, f["exposure-time"], f["gain"], f["score"], f["evaluations"]))
    return msgs, events, warnings, errors, eos


def print_trace(msgs):
    """One line per run of frames with the same command in effect."""
    runs = []
    for m in msgs:
        key = (m["command-id"], m["controls-known"], m["exposure-time"], m["gain"], m["state"])
        if runs and runs[-1][0] == key:
            runs[-1][1].append(m)
        else:
            runs.append((key, [m]))
    for (cid, known, exposure, gain, state), ms in runs:
        lo, hi = min(m["mean"] for m in ms), max(m["mean"] for m in ms)
        print("  frames %d-%d: command %d%s, %.0f us, %.1f dB, mean %.1f..%.1f, %s"
              % (ms[0]["frame"], ms[-1]["frame"], cid, "" if known else " (unknown)", exposure,
                 gain, lo, hi, state))


def codes(msg):
    """The brightness and gain codes behind a message's exposure-time/gain."""
    return (round(msg["exposure-time"] / EXPOSURE_UNIT_US), round(msg["gain"] / GAIN_DB_PER_UNIT))


def rank(values):
    order = sorted(range(len(values)), key=lambda i: values[i])
    ranks = [0.0] * len(values)
    for r, i in enumerate(order):
        ranks[i] = float(r)
    return ranks


def spearman(x, y):
    rx, ry = rank(x), rank(y)
    n = len(x)
    mx, my = sum(rx) / n, sum(ry) / n
    sxy = sum((a - mx) * (b - my) for a, b in zip(rx, ry))
    sxx = sum((a - mx) ** 2 for a in rx)
    syy = sum((b - my) ** 2 for b in ry)
    return sxy / (sxx * syy) ** 0.5 if sxx > 0 and syy > 0 else 0.0


def median(values):
    s = sorted(values)
    return s[len(s) // 2] if len(s) % 2 else 0.5 * (s[len(s) // 2 - 1] + s[len(s) // 2])


def case_control(dev):
    # Start from the driver's own automatic gain, which the element must turn off.
    ctl_set(dev, gain_automatic=1, brightness=128)
    check(ctl_get(dev, ["gain_automatic"]) == {"gain_automatic": 1}, "gain_automatic is on before")

    during = {}

    def read_while_streaming(msgs, events):
        # Once converged, the element commands the best point and holds it: read
        # the device while v4l2src streams, when that point has been in effect
        # for two frames (so no newer command is pending).
        best = [f for n, f in events if n == "noiseawareae-converged"]
        if during or not best or len(msgs) < 2:
            return
        if msgs[-1]["command-id"] == msgs[-2]["command-id"] and msgs[-1]["controls-known"] and \
                codes(msgs[-1]) == codes(best[-1]):
            during["ctl"] = ctl_get(dev, ["brightness", "gain"])
            during["msg"] = msgs[-1]

    props = ("mode=control gain-control-id=0x%x exposure-control-id=0x%x exposure-unit-us=%g "
             "exposure-min=1000 exposure-max=25500 gain-min=0 gain-max=24 interval=0"
             % (CID_GAIN, CID_BRIGHTNESS, EXPOSURE_UNIT_US))
    # 200 frames: a search ends after at most max-evaluations (30) trial points
    # of settle-frames + 1 (4) frames each; vivid's converges in about 20.
    msgs, events, warnings, errors, eos = run_pipeline(dev, props, 200, read_while_streaming)
    check(eos and not errors, "pipeline ran to EOS without errors")
    check(not warnings, "no warnings")
    if not check(len(msgs) >= 100, "at least 100 frame messages (got %d)" % len(msgs)):
        return
    after = ctl_get(dev, ["gain_automatic", "brightness", "gain"])
    print("read back after EOS: %s" % after)

    # The search ran: states, evaluations, distinct commands actually in effect.
    # A 2-D Nelder-Mead search scores at least its initial simplex (3 vertices).
    states = {m["state"] for m in msgs}
    check("searching" in states, "state 'searching' reported (states: %s)" % sorted(states))
    evaluations = max(m["evaluations"] for m in msgs)
    check(evaluations >= 3, "at least 3 trial points scored (%d)" % evaluations)
    # The controller scores the first frame attributed to each command (the
    # element's settle-frames have passed); the next command is issued on that
    # frame, so later frames of the same id may already show the next one.
    firsts = [m for i, m in enumerate(msgs) if m["controls-known"] and
              (i == 0 or msgs[i - 1]["command-id"] != m["command-id"])]
    scored = [m for m in firsts if m["command-id"] > 0]
    points = {codes(m) for m in scored}
    check(len(points) >= 3, "at least 3 distinct commanded (brightness, gain) points scored "
          "(%d)" % len(points))

    # The scored frames' mean intensity follows the commanded brightness.
    by_brightness = {}
    for m in firsts:  # with the driver's values before the first command
        by_brightness.setdefault(codes(m)[0], []).append(m["mean"])
    levels = sorted(by_brightness)
    means = [median(by_brightness[b]) for b in levels]
    print("brightness code -> median mean intensity of scored frames: " +
          ", ".join("%d->%.1f" % bm for bm in zip(levels, means)))
    if check(len(levels) >= 3, "at least 3 brightness levels scored (%d)" % len(levels)):
        rho = spearman(levels, means)
        check(rho >= 0.9, "mean intensity rises with brightness (Spearman %.3f >= 0.9)" % rho)
        # vivid adds (brightness - 128) to luma (clipped): about 1 per code.
        check(means[-1] - means[0] >= 0.25 * (levels[-1] - levels[0]),
              "mean intensity moves by >= 0.25 per brightness code (%.1f over %d codes)"
              % (means[-1] - means[0], levels[-1] - levels[0]))

    # The driver holds what the element last commanded (no command is pending
    # once it has converged and held the point for a few frames).
    check(after.get("gain_automatic") == 0, "the element switched gain_automatic off")
    converged = [f for n, f in events if n == "noiseawareae-converged"]
    restarted = [f for n, f in events if n == "noiseawareae-restarted"]
    if check(converged, "the search converged (%d evaluations max)" % evaluations):
        check(not restarted, "no restart on vivid's static picture")
        last = msgs[-1]
        b, g = codes(last)
        check(last["state"] == "converged" and all(m["command-id"] == last["command-id"]
                                                   for m in msgs[-4:]),
              "the last frames show one settled command (id %d)" % last["command-id"])
        check(after.get("brightness") == b and after.get("gain") == g,
              "read back after EOS brightness=%s gain=%s == last commanded %d, %d "
              "(%.0f us, %.1f dB)" % (after.get("brightness"), after.get("gain"), b, g,
                                      last["exposure-time"], last["gain"]))
        cb, cg = codes(converged[-1])
        check((cb, cg) == (b, g), "the held point is the converged best (%d, %d)" % (cb, cg))
        if check("ctl" in during, "read back while streaming, after convergence"):
            db, dg = codes(during["msg"])
            check(during["ctl"] == {"brightness": db, "gain": dg},
                  "read back while streaming %s == in effect %d, %d" % (during["ctl"], db, dg))


def case_missing_control(dev):
    ctl_set(dev, gain_automatic=1, brightness=128)
    props = ("mode=control gain-control-id=0x%x exposure-control-id=0x%x interval=0"
             % (CID_GAIN, CID_EXPOSURE_ABSOLUTE))
    msgs, events, warnings, errors, eos = run_pipeline(dev, props, 60)
    check(eos and not errors, "pipeline ran to EOS without errors")
    check(len(msgs) >= 50, "frames kept flowing (%d messages for 60 frames)" % len(msgs))
    check(len(warnings) == 1, "exactly one warning (%d)" % len(warnings))
    check(any("0x009a0902" in w.lower() for w in warnings),
          "the warning names the missing control 0x009a0902")
    # The control the device has is still driven.
    after = ctl_get(dev, ["gain_automatic", "brightness"])
    check(after.get("gain_automatic") == 0, "gain is still driven: gain_automatic switched off")
    check(after.get("brightness") == 128, "brightness untouched (%s)" % after.get("brightness"))


def case_out_of_range(dev):
    ctl_set(dev, gain_automatic=1, brightness=128)
    # exposure-max 50000 us = brightness code 500, above vivid's 255.
    props = ("mode=control gain-control-id=0x%x exposure-control-id=0x%x exposure-unit-us=%g "
             "exposure-min=1000 exposure-max=50000 interval=0"
             % (CID_GAIN, CID_BRIGHTNESS, EXPOSURE_UNIT_US))
    msgs, events, warnings, errors, eos = run_pipeline(dev, props, 90)
    check(eos and not errors, "pipeline ran to EOS without errors")
    check(len(msgs) >= 80, "frames kept flowing (%d messages for 90 frames)" % len(msgs))
    check(len(warnings) == 1, "exactly one warning (%d)" % len(warnings))
    check(any("exposure-max" in w and "50000" in w for w in warnings),
          "the warning names exposure-max 50000")
    top = max((m["exposure-time"] for m in msgs if m["controls-known"]), default=0.0)
    check(top <= 255 * EXPOSURE_UNIT_US, "no exposure above the control's range in effect "
          "(max %.0f us)" % top)
    check(len({m["exposure-time"] for m in msgs}) >= 2, "the search still ran")


def case_wrong_type(dev):
    ctl_set(dev, gain_automatic=1, brightness=128)
    # gain_automatic (0x980912) is a boolean: not usable as gain.
    props = ("mode=control gain-control-id=0x980912 exposure-control-id=0x%x exposure-unit-us=%g "
             "exposure-min=1000 exposure-max=25500 interval=0" % (CID_BRIGHTNESS, EXPOSURE_UNIT_US))
    msgs, events, warnings, errors, eos = run_pipeline(dev, props, 60)
    check(eos and not errors, "pipeline ran to EOS without errors")
    check(len(msgs) >= 50, "frames kept flowing (%d messages for 60 frames)" % len(msgs))
    check(len(warnings) == 1, "exactly one warning (%d)" % len(warnings))
    check(any("0x00980912" in w and "integer" in w for w in warnings),
          "the warning names 0x00980912 and why it is unusable")
    after = ctl_get(dev, ["gain_automatic", "brightness"])
    check(after.get("gain_automatic") == 1,
          "gain not controlled, so the driver's automatic gain is left on")
    commanded = {codes(m)[0] for m in msgs if m["command-id"] > 0}
    check(len(commanded) >= 2, "brightness still driven: commanded %s" % sorted(commanded))
    last = msgs[-1] if msgs else {"exposure-time": -1.0}
    check(after.get("brightness") == round(last["exposure-time"] / EXPOSURE_UNIT_US),
          "brightness read back %s == last in effect %.0f us"
          % (after.get("brightness"), last["exposure-time"]))


def main():
    cases = {"control": case_control, "missing-control": case_missing_control,
             "out-of-range": case_out_of_range, "wrong-type": case_wrong_type}
    names = sys.argv[1:] or list(cases)
    dev = "/dev/video0"
    if any(n not in cases for n in names):
        print("usage: vivid_check.py [%s]...  (default: all)" % "|".join(cases))
        return 2
    # One process for all cases: loading the plugin (and OpenCV's dependencies)
    # under emulation takes seconds.
    Gst.init(None)
    if Gst.ElementFactory.find("noiseawareae") is None:
        print("FAILED: the noiseawareae element is not found (GST_PLUGIN_PATH?)")
        return 1
    failed = 0
    for name in names:
        print("## case %s" % name)
        del failures[:]
        t0 = time.monotonic()
        try:
            cases[name](dev)
        except Exception as e:  # noqa: BLE001 -- report and go on with the next case
            check(False, "%s: %s" % (type(e).__name__, e))
        secs = time.monotonic() - t0
        if failures:
            failed += 1
            print("not ok - %s (%.1f s): %s" % (name, secs, "; ".join(failures)))
        else:
            print("ok - %s (%.1f s)" % (name, secs))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
