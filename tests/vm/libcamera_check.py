#!/usr/bin/python3
"""noiseawareae on real libcamerasrc 0.4.0 and 0.7.1 (Debian 13) with nae-uvc-cam (issue 16).

Usage:
  libcamera_check.py guest OUT_DIR VERSION   in the guest (Debian 13 root, udev running):
                                             libcamerasrc ! noiseawareae ! fakesink on the
                                             emulated camera; writes OUT_DIR/libcamera-results.json
  libcamera_check.py verify VERSION CAMERA_LOG RESULTS BUILD_DIR
                                             on the host: the camera's log and the ground truth
                                             stamped into the frames against what the element did

The camera, its scene and its stamps are the uvcvideo test's (uvc_check.py), so
the camera options come from uvc_check.py camera-args.  VERSION 0.4: libcamerasrc
has no exposure-time-mode, so the element must warn once that the camera's AE is
left as it is, never set ae-enable (libcamera 0.4.0 aborts), and the stream must
keep running.  VERSION 0.7: the element switches AE off through the per-control
modes and drives exposure and gain; the setting it converges to, as the camera
applied it, must meet the uvcvideo test's bound on the scene's sweep.
"""
import json
import os
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import uvc_check as uc  # noqa: E402  the camera, its stamps, the control-log and sweep checks
import vivid_check as vc  # noqa: E402
from vivid_check import check  # noqa: E402

FRAMES = uc.FRAMES
CAPS = "video/x-raw,format=YUY2,width=%d,height=%d" % (uc.WIDTH, uc.HEIGHT)
PROPS = ["exposure-time", "analogue-gain", "ae-enable", "exposure-time-mode", "analogue-gain-mode"]


def describe_properties(element):
    out = {}
    for name in PROPS:
        pspec = element.find_property(name)
        if pspec is None:
            continue
        info = {"type": pspec.value_type.name}
        for k in ("minimum", "maximum", "default_value"):
            if hasattr(pspec, k):
                info[k] = str(getattr(pspec, k))
        out[name] = info
    return out


def guest(out_dir, version):
    Gst = vc.Gst
    Gst.init(None)
    cam = subprocess.run(["cam", "-l"], capture_output=True, text=True)
    print("cam -l (libcamera-tools 0.4): " + (cam.stdout + cam.stderr).strip().replace("\n", "; "))
    factory = Gst.ElementFactory.find("libcamerasrc")
    if not check(factory is not None, "libcamerasrc is available"):
        return 1
    plugin_version = factory.get_plugin().get_version()
    print("libcamerasrc plugin version %s" % plugin_version)
    check(plugin_version.startswith(version), "libcamerasrc is libcamera %s (%s)" % (version, plugin_version))
    props = describe_properties(factory.create(None))
    print("properties: %s" % json.dumps(props))
    stamps = {}

    def on_buffer(buf):
        size = buf.get_size()
        rows = buf.extract_dup(size - uc.STAMP_ROWS * 2 * uc.WIDTH, uc.STAMP_ROWS * 2 * uc.WIDTH)
        stamps[buf.pts] = uc.decode_stamp(rows)

    element_props = "mode=control interval=0 roi-height=%d" % (uc.HEIGHT - uc.STAMP_ROWS)
    t0 = time.monotonic()
    msgs, events, warnings, errors, eos = vc.run_pipeline(
        None, element_props, FRAMES, caps=CAPS + " ! identity eos-after=%d" % FRAMES,
        on_buffer=on_buffer, source="libcamerasrc name=src")
    secs = time.monotonic() - t0
    dev, _ = uc.find_camera()
    after = vc.ctl_get(dev, ["auto_exposure", "exposure_time_absolute", "gain"]) if dev else {}
    print("uvcvideo controls after the pipeline: %s" % after)
    results = {"version": version, "plugin_version": plugin_version, "properties": props,
               "pipeline_s": secs, "after": after, "messages": msgs, "events": [[n, f] for n, f in events],
               "warnings": warnings, "errors": errors, "eos": eos,
               "stamps": {str(k): v for k, v in stamps.items()}}
    with open(os.path.join(out_dir, "libcamera-results.json"), "w") as f:
        json.dump(results, f)
    print("guest: %d frames in %.1f s (%.1f fps through the element)"
          % (len(msgs), secs, len(msgs) / secs if secs > 0 else 0.0))
    check(eos and not errors, "pipeline ran to EOS without errors")
    units = sorted(set(str(m.get("gain-unit")) for m in msgs))
    check(units == ["db"], "the messages say the gain is in dB (libcamera's AnalogueGain has a "
          "unit) (%s)" % ",".join(units))
    return 1 if vc.failures else 0


def sets_of(log):
    return [e for e in log if e.get("event") == "control" and e.get("request") == "SET_CUR"
            and e.get("control") in ("ae_mode", "exposure_time_absolute", "gain")]


def verify_stream(res, frames_log):
    """Stable: ran to EOS, nearly every frame through the element, stamps match the camera."""
    check(res["eos"] and not res["errors"], "the guest pipeline ran to EOS without errors (%s)"
          % "; ".join(res["errors"]))
    check(len(res["messages"]) >= FRAMES * 0.9,
          "frame messages for %d of %d frames (the stream kept running)" % (len(res["messages"]), FRAMES))
    logged = {e["frame"]: e for e in frames_log}
    stamps = [s for s in res["stamps"].values()]
    decoded = [s for s in stamps if s is not None]
    check(decoded and len(decoded) == len(stamps),
          "every frame's stamp decodes (%d of %d)" % (len(decoded), len(stamps)))
    check(all(s["frame"] in logged and logged[s["frame"]]["exposure_100us"] == s["exposure_100us"]
              and logged[s["frame"]]["gain_code"] == s["gain_code"] for s in decoded),
          "every stamp matches the camera's frame log")
    return decoded


def verify_04(res, sets):
    ours = [w for w in res["warnings"] if w.startswith("nae: ")]
    check(len(res["warnings"]) == 1 and len(ours) == 1,
          "exactly one warning, from the element (%d: %s)" % (len(res["warnings"]), res["warnings"]))
    check(ours and "libcamera < 0.5" in ours[0] and "driving analogue-gain only" in ours[0],
          "it says the AE cannot be switched off and only the gain is driven")
    check(not any(e["control"] == "ae_mode" for e in sets), "the camera's AE mode was never touched")
    check(not any(e["control"] == "exposure_time_absolute" for e in sets),
          "no exposure reached the camera (a failing request would make libcamerasrc 0.4 abort)")
    check(res["after"].get("auto_exposure") == 3, "the camera is still in aperture priority (%s)"
          % res["after"])
    check(any(e["control"] == "gain" for e in sets), "the camera got gain commands")


def libcamera_uvc_codes(exposure_us, gain_db):
    """The V4L2 codes libcamera 0.7's UVC handler derives from a request
    (pipeline/uvcvideo/uvcvideo.cpp, processControl): ExposureTime / 100,
    truncated; AnalogueGain linear in the code with 1.0 at the default code, 4.0
    at the maximum, or 0.5 at the minimum where that line would go below 0.5."""
    lo, default, hi = 0, uc.GAIN_DEFAULT_CODE, uc.GAIN_MAX_CODE
    m = (4.0 - 1.0) / (hi - default)
    p = 1.0 - m * default
    if m * lo + p < 0.5:
        m = (1.0 - 0.5) / (default - lo)
        p = 1.0 - m * default
    analogue = 10.0 ** (gain_db / 20.0)
    return int(exposure_us) // 100, int(round((analogue - p) / m))


def verify_scored(res):
    """The first settled frame of each command (the one the search scores) shows
    what the element believed: a command libcamerasrc dropped would not."""
    scored, wrong, prev = [], [], None
    for m in res["messages"]:
        truth = res["stamps"].get(str(m["timestamp"]))
        if truth is None or m["settling"] or not m["controls-known"] or m["command-id"] == 0:
            continue
        if m["command-id"] != prev:
            scored.append(m)
            if libcamera_uvc_codes(m["exposure-time"], m["gain"]) != (truth["exposure_100us"],
                                                                      truth["gain_code"]):
                wrong.append((m, truth))
        prev = m["command-id"]
    for m, truth in wrong[:8]:
        print("  command %d scored on frame %d: element %.0f us %.2f dB, camera %d x100 us gain %d"
              % (m["command-id"], m["frame"], m["exposure-time"], m["gain"], truth["exposure_100us"],
                 truth["gain_code"]))
    check(len(scored) >= 3 and not wrong,
          "every scored frame shows the command the element believed in effect (%d wrong of %d)"
          % (len(wrong), len(scored)))


def verify_07(res, sets, decoded, build):
    check(not res["warnings"], "no warnings (%s)" % res["warnings"])
    manual = next((i for i, e in enumerate(sets) if e["control"] == "ae_mode" and e["value"] == 1), None)
    check(manual is not None, "the camera got SET_CUR auto-exposure mode = manual")
    first_exposure = next((i for i, e in enumerate(sets) if e["control"] == "exposure_time_absolute"),
                          len(sets))
    check(manual is not None and manual < first_exposure, "manual mode came before the first exposure")
    check(all(e["status"] == "ok" for e in sets), "no SET_CUR stalled")
    exposures = {e["value"] for e in sets if e["control"] == "exposure_time_absolute"}
    check(len(exposures) >= 2, "the camera got >= 2 different exposure times (%d)" % len(exposures))
    gains = {e["value"] for e in sets if e["control"] == "gain"}
    print("gain codes commanded through libcamera: %s (the camera's default is %d)"
          % (sorted(gains), uc.GAIN_DEFAULT_CODE))
    check(res["after"].get("auto_exposure") == 1, "auto exposure is manual after the run (%s)"
          % res["after"])
    verify_scored(res)
    # libcamerasrc reports no applied values: judge what the camera held at the end.
    last = decoded[-1]
    applied = {"exposure-time": last["exposure_100us"] * uc.EXPOSURE_UNIT_US,
               "gain": last["gain_code"] * uc.GAIN_DB_PER_CODE}
    print("the camera held %.0f us %.1f dB at the last frame (camera frame %d)"
          % (applied["exposure-time"], applied["gain"], last["frame"]))
    # libcamera's UVC handler maps AnalogueGain 1.0 to the camera's default gain code
    # (120 = 12 dB here), and analogue gain is >= 1 to the element: it cannot ask for
    # less.  The sweep over the whole box says what that costs (printed); the
    # verdict is on the box the element can reach (docs/element.md, limits).
    exe = os.path.join(build, "src", "tools", "nae-sim")
    full = uc.nae_sim(exe, "--sweep", *uc.SWEEP)
    grid = [p for p in full if "score" in p and "sweep" not in p and p["valid"]]
    at = uc.nae_sim(exe, "--score-at", "%g:%g" % (applied["exposure-time"], applied["gain"]),
                    "--sweep-seeds", "3")[0]
    best, med = full[-1]["best_score"], vc.median([p["score"] for p in grid])
    print("whole box (gain from 0 dB, as uvcvideo): best %.4f at %.0f us %.1f dB, median %.4f; "
          "the held setting scores %.4f = best - %.0f%% of (best - median) (uvcvideo's bound: 10%%)"
          % (best, full[-1]["best_exposure_us"], full[-1]["best_gain_db"], med, at["score"],
             100 * (best - at["score"]) / (best - med)))
    reachable = uc.GAIN_DEFAULT_CODE * uc.GAIN_DB_PER_CODE
    print("reachable box: gain >= %.1f dB (the camera's default)" % reachable)
    uc.verify_convergence(res["events"], build, applied=applied, gain_min_db=reachable)


def verify(version, camera_log, results_path, build):
    log = [json.loads(line) for line in open(camera_log) if line.strip()]
    res = json.load(open(results_path))
    sets = sets_of(log)
    print("camera log: SET_CUR %s" % ", ".join("%s=%d%s" % (e["control"], e["value"],
                                                           "" if e["status"] == "ok" else " " + e["status"])
                                              for e in sets[:40]))
    decoded = verify_stream(res, [e for e in log if e.get("event") == "frame"])
    if version == "0.4":
        verify_04(res, sets)
    else:
        verify_07(res, sets, decoded, build)
    print("guest pipeline (libcamera %s): %d frames in %.1f s"
          % (res["plugin_version"], len(res["messages"]), res["pipeline_s"]))
    return 1 if vc.failures else 0


def main():
    if len(sys.argv) == 4 and sys.argv[1] == "guest":
        return guest(sys.argv[2], sys.argv[3])
    if len(sys.argv) == 6 and sys.argv[1] == "verify":
        return verify(*sys.argv[2:])
    print(__doc__)
    return 2


if __name__ == "__main__":
    sys.exit(main())
