#!/usr/bin/python3
"""noiseawareae on the real uvcvideo driver, with nae-uvc-cam as the webcam (issue 16).

Usage:
  uvc_check.py camera-args             the nae-uvc-cam options of the test (run-uvc.sh)
  uvc_check.py guest OUT_DIR           in the guest: v4l2src ! noiseawareae ! fakesink on
                                       the emulated camera; writes OUT_DIR/uvc-results.json
  uvc_check.py verify CAMERA_LOG RESULTS BUILD_DIR
                                       on the host, after the guest: what the element
                                       believed against the camera's ground truth, and the
                                       converged setting against the scene's sweep (nae-sim)
                                       and camsimsrc's on the same scene

The camera stamps each frame's sensor frame number, exposure (100 us codes) and
gain code into its last 8 rows (src/uvc/uvc_stamp.hpp); the guest reads them in a
probe after the element, keyed by buffer timestamp, so no sequence number is
trusted.  The element analyses only the rows above the stamp (roi-height).
"""
import json
import os
import re
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import vivid_check as vc  # noqa: E402  the vivid test's pipeline runner, check() and median()
from vivid_check import check, median  # noqa: E402

# The emulated camera (nae-uvc-cam) and the same scene for nae-sim's sweep.
SCENE_SEED = 1
BRIGHTNESS = 8.0            # e-/us of a white pixel
WIDTH, HEIGHT = 320, 240
STAMP_ROWS = 8
STAMP_BITS = 80
FPS = 30
# A set value is in the picture two frames later; NAE_UVC_DELAY overrides it for
# experiments (a camera slower than settle-frames must fail the attribution check).
DELAY_FRAMES = int(os.environ.get("NAE_UVC_DELAY", "2"))
EXPOSURE_UNIT_US = 100.0    # exposure_time_absolute
GAIN_MAX_CODE = 240
GAIN_DB_PER_CODE = 0.1      # what nae-uvc-cam simulates, told to the element (gain-db-per-unit)
# Power-on setting, far from good on this scene (25 ms x 12 dB: overexposed), so
# the element has to drive both exposure and gain down; the verdict checks that
# staying there would fail.
EXPOSURE_DEFAULT_CODE = 250
GAIN_DEFAULT_CODE = 120
FRAMES = 150
# The second run (gain step not stated): its start (exposure, gain codes) and length.
UNSTATED_START_CODES = (20, 120)
UNSTATED_FRAMES = 90
# The verdict: converged score >= best - TOLERANCE * (best - median) of the sweep.
TOLERANCE = 0.10
SWEEP = ["--sweep-exposures", "21", "--sweep-gains", "13", "--sweep-seeds", "2"]


def camera_args():
    return ["--seed", str(SCENE_SEED), "--brightness", str(BRIGHTNESS), "--width", str(WIDTH),
            "--height", str(HEIGHT), "--fps", str(FPS), "--delay", str(DELAY_FRAMES),
            "--gain-max", str(GAIN_MAX_CODE), "--gain-db-per-code", str(GAIN_DB_PER_CODE),
            "--exposure-default", str(EXPOSURE_DEFAULT_CODE), "--gain-default", str(GAIN_DEFAULT_CODE)]


def decode_stamp(rows):
    """Ground truth from the last STAMP_ROWS rows of a YUYV frame (bytes), or None."""
    stride = 2 * WIDTH
    block = WIDTH // STAMP_BITS
    bits = []
    for b in range(STAMP_BITS):
        total = n = 0
        for y in range(1, STAMP_ROWS - 1):
            row = y * stride
            for x in range(b * block, (b + 1) * block):
                total += rows[row + 2 * x]
                n += 1
        bits.append(1 if 2 * total > n * (16 + 235) else 0)

    def take(start, count):
        v = 0
        for bit in bits[start:start + count]:
            v = (v << 1) | bit
        return v
    if take(0, 8) != 0xA5:
        return None
    frame, exposure, gain, check = take(8, 24), take(32, 16), take(48, 16), take(64, 16)
    expect = (0x5A5A ^ (frame & 0xFFFF) ^ (frame >> 16) ^ exposure ^
              (((gain << 5) | (gain >> 11)) & 0xFFFF)) & 0xFFFF
    if check != expect:
        return None
    return {"frame": frame, "exposure_100us": exposure, "gain_code": gain}


# ---------------------------------------------------------------- guest side

def find_camera():
    """The uvcvideo capture node of nae-uvc-cam, waiting up to 30 s for enumeration."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < 30.0:
        base = "/sys/class/video4linux"
        for node in sorted(os.listdir(base)) if os.path.isdir(base) else []:
            try:
                name = open(os.path.join(base, node, "name")).read()
                index = open(os.path.join(base, node, "index")).read().strip()
            except OSError:
                continue
            if "nae-uvc-cam" in name and index == "0" and os.path.exists("/dev/" + node):
                return "/dev/" + node, time.monotonic() - t0
        time.sleep(0.2)
    return None, time.monotonic() - t0


def guest(out_dir):
    dev, waited = find_camera()
    if not check(dev is not None, "uvcvideo bound nae-uvc-cam (%.1f s)" % waited):
        return 1
    print("camera: %s" % dev)
    ctrls = subprocess.run(["v4l2-ctl", "-d", dev, "--list-ctrls-menus"], capture_output=True,
                           text=True).stdout
    print(ctrls)
    for name in ("auto_exposure", "exposure_time_absolute", "gain"):
        check(re.search(r"^\s*%s 0x" % name, ctrls, re.M) is not None,
                 "v4l2-ctl lists %s" % name)
    before = vc.ctl_get(dev, ["auto_exposure", "exposure_time_absolute", "gain"])
    check(before.get("auto_exposure") == 3, "the camera starts in aperture priority (%s)" % before)
    # Exposure time is inactive in aperture priority: the camera stalls SET_CUR with
    # error code 2 (wrong state), which uvcvideo reports as EACCES.
    refused = subprocess.run(["v4l2-ctl", "-d", dev, "--set-ctrl=exposure_time_absolute=50"],
                             capture_output=True, text=True)
    check(refused.returncode != 0 and "Permission denied" in refused.stderr,
             "setting the exposure in aperture priority fails with EACCES (%s)"
             % refused.stderr.strip().replace("\n", "; "))

    vc.Gst.init(None)
    stamps = {}

    def on_buffer(buf):
        size = buf.get_size()
        rows = buf.extract_dup(size - STAMP_ROWS * 2 * WIDTH, STAMP_ROWS * 2 * WIDTH)
        stamps[buf.pts] = decode_stamp(rows)

    caps = "video/x-raw,format=YUY2,width=%d,height=%d,framerate=%d/1" % (WIDTH, HEIGHT, FPS)
    # Experiments (NAE_UVC_UPSTREAM=queue tests/vm/run-uvc.sh build): elements between the
    # caps and the element, passed by run-uvc.sh in a file, since the guest's environment
    # is not the host's.
    upstream_file = os.path.join(os.environ.get("NAE_BUILD_DIR", ""), "tests", "vm", "uvc-upstream.txt")
    upstream = open(upstream_file).read().strip() if os.path.exists(upstream_file) else ""
    if upstream:
        caps += " ! " + upstream
    # The element's own settle-frames default (what a user gets); the camera's gain unit
    # stated, as a user of a webcam with a documented gain step would.
    props = "mode=control interval=0 roi-height=%d gain-db-per-unit=%g" % (HEIGHT - STAMP_ROWS,
                                                                         GAIN_DB_PER_CODE)
    t0 = time.monotonic()
    msgs, events, warnings, errors, eos = vc.run_pipeline(dev, props, FRAMES, caps=caps,
                                                          on_buffer=on_buffer)
    secs = time.monotonic() - t0
    check(eos and not errors, "pipeline ran to EOS without errors")
    check(not warnings, "no warnings")
    check(len(msgs) >= FRAMES * 0.9, "frame messages for %d of %d frames" % (len(msgs), FRAMES))
    units = sorted(set(str(m.get("gain-unit")) for m in msgs))
    check(units == ["stated"], "the messages say the gain is a uvcvideo code in the stated unit (%s)"
          % ",".join(units))
    after = vc.ctl_get(dev, ["auto_exposure", "exposure_time_absolute", "gain"])
    print("read back after EOS: %s" % after)
    check(after.get("auto_exposure") == 1, "the element switched auto exposure to manual")
    results = {"device": dev, "before": before, "after": after, "pipeline_s": secs,
               "messages": msgs, "events": [[n, f] for n, f in events], "warnings": warnings,
               "errors": errors, "stamps": {str(k): v for k, v in stamps.items()}}
    with open(os.path.join(out_dir, "uvc-results.json"), "w") as f:
        json.dump(results, f)
    print("guest: %d frames in %.1f s (%.1f fps through the element)"
          % (len(msgs), secs, len(msgs) / secs if secs > 0 else 0.0))
    unstated_gain_step(dev, caps)
    return 1 if vc.failures else 0


def unstated_gain_step(dev, caps):
    """The same camera with its gain step left to the element: the assumed 0.1 dB per
    code is what nae-uvc-cam renders, so uvcvideo's frames must confirm it (gain-unit
    ends "measured", no warning: a step measured more than 15 % off would warn and be
    used instead; docs/algorithm.md 4e).  Started at a high gain, 2 ms x code 120, as
    a camera left there by its own AE would be; the ladder at the lowest gain then
    brackets that brightness."""
    subprocess.run(["v4l2-ctl", "-d", dev,
                    "--set-ctrl=exposure_time_absolute=%d,gain=%d" % (UNSTATED_START_CODES)],
                   check=False)
    print("second run from %s" % vc.ctl_get(dev, ["auto_exposure", "exposure_time_absolute", "gain"]))
    props = "mode=control interval=0 roi-height=%d" % (HEIGHT - STAMP_ROWS)
    msgs, _events, warnings, errors, eos = vc.run_pipeline(dev, props, UNSTATED_FRAMES, caps=caps)
    check(eos and not errors, "gain step unstated: pipeline ran to EOS without errors")
    check(not warnings, "gain step unstated: no warnings (%s)" % "; ".join(warnings))
    for m in msgs[:12]:  # the start: frames before the first command
        print("  frame %s: %.0f us %.1f dB mean %.1f %s, gain %s" % (
            m.get("frame"), m.get("exposure-time"), m.get("gain"), m.get("mean"),
            "settling" if m.get("settling") else "settled", m.get("gain-unit")))
    units = [str(m.get("gain-unit")) for m in msgs]
    changes = [u for i, u in enumerate(units) if i == 0 or u != units[i - 1]]
    check(changes == ["assumed", "measured"], "gain step unstated: the messages' gain-unit goes "
          "from assumed to measured (%s, measured from message %s of %d)"
          % (" -> ".join(changes), units.index("measured") if "measured" in units else "-",
             len(units)))


# ---------------------------------------------------------------- host side

def nae_sim(exe, *args, gain_min_db=0.0):
    base = [exe, "--width", str(WIDTH), "--height", str(HEIGHT - STAMP_ROWS), "--seed",
            str(SCENE_SEED), "--brightness", str(BRIGHTNESS), "--exposure-min", "100",
            "--exposure-max", str(333 * EXPOSURE_UNIT_US), "--gain-min", "%g" % gain_min_db, "--gain-max",
            str(GAIN_MAX_CODE * GAIN_DB_PER_CODE)]
    out = subprocess.run(base + list(args), capture_output=True, text=True, check=True).stdout
    return [json.loads(line) for line in out.splitlines() if line.startswith("{")]


def verify_controls(log):
    controls = [e for e in log if e.get("event") == "control" and "control" in e]
    sets = [e for e in controls if e["request"] == "SET_CUR"]
    by = {}
    for e in sets:
        by.setdefault((e["control"], e["status"]), []).append(e)
    print("camera log: %d control requests, SET_CUR: %s" % (
        len(controls), ", ".join("%s %s x%d" % (c, s, len(v)) for (c, s), v in sorted(by.items()))))
    check(any(e["control"] == "ae_mode" and e["value"] == 1 and e["status"] == "ok" for e in sets),
          "the camera got SET_CUR auto-exposure mode = manual")
    stalls = [e for e in sets if e["status"] == "stall"]
    for e in stalls:
        print("  stalled: SET_CUR %s = %d (error %d) before frame %d"
              % (e["control"], e["value"], e.get("error", -1), e["next_frame"]))
    # uvcvideo (6.1) refuses an exposure while auto_exposure is not manual itself
    # (EACCES, the guest's probe) without asking the camera, and the element switches
    # to manual before it sets one: the camera never has to stall.
    check(not stalls, "no SET_CUR stalled (%d)" % len(stalls))
    first_manual = next((i for i, e in enumerate(sets) if e["control"] == "ae_mode"), len(sets))
    check(not any(e["control"] == "exposure_time_absolute" for e in sets[:first_manual]),
          "no exposure reached the camera before manual mode (the guest's probe did not)")
    check(len(by.get(("exposure_time_absolute", "ok"), [])) >= 2,
          "the camera got >= 2 exposure times")
    check(len(by.get(("gain", "ok"), [])) >= 1, "the camera got gain commands")


def verify_attribution(msgs, stamps, frames_log):
    """What the element says was in effect for a frame against what the camera used."""
    logged = {e["frame"]: e for e in frames_log}
    decoded = [s for s in stamps.values() if s is not None]
    check(len(decoded) == len(stamps) and len(decoded) > 0,
          "every frame's stamp decodes (%d of %d)" % (len(decoded), len(stamps)))
    check(all(s["frame"] in logged and logged[s["frame"]]["exposure_100us"] == s["exposure_100us"]
              and logged[s["frame"]]["gain_code"] == s["gain_code"] for s in decoded),
          "every stamp matches the camera's frame log")
    rows = []
    for m in msgs:
        truth = stamps.get(str(m["timestamp"]))
        if truth is None or not m["controls-known"]:
            continue
        believed = (round(m["exposure-time"] / EXPOSURE_UNIT_US), round(m["gain"] / GAIN_DB_PER_CODE))
        rows.append((m, truth, believed == (truth["exposure_100us"], truth["gain_code"])))
    settled = [r for r in rows if not r[0]["settling"]]
    scored = [r for i, r in enumerate(settled)
              if r[0]["command-id"] > 0 and (i == 0 or settled[i - 1][0]["command-id"] != r[0]["command-id"])]
    wrong = [r for r in settled if not r[2]]
    print("attribution: %d frames with known controls, %d not settling, %d of them wrong; "
          "%d first frames of a command (the scored ones)" % (len(rows), len(settled), len(wrong),
                                                               len(scored)))
    for m, truth, _ in wrong[:12]:
        print("  frame %d (camera frame %d): element %.0f us %.1f dB (command %d), camera %d x100 us "
              "gain %d" % (m["frame"], truth["frame"], m["exposure-time"], m["gain"],
                           m["command-id"], truth["exposure_100us"], truth["gain_code"]))
    check(len(scored) >= 3, "at least 3 commands scored (%d)" % len(scored))
    check(all(ok for _, _, ok in scored),
          "every scored frame shows the exposure and gain the element believed (%d of %d)"
          % (sum(ok for _, _, ok in scored), len(scored)))
    check(not wrong, "every settled frame is attributed right (%d wrong of %d)"
          % (len(wrong), len(settled)))
    gaps = [b["frame"] - a["frame"] for a, b in zip(decoded, decoded[1:])]
    if gaps:
        print("camera frames skipped between delivered ones: %d (largest gap %d)"
              % (sum(g - 1 for g in gaps if g > 1), max(gaps)))


def camsimsrc_converged(build):
    """The same scene and camera delay on camsimsrc (host, exact per-frame reports):
    the element's converged point there, or None."""
    plugins = os.path.join(os.path.abspath(build), "tests", "vm", "host-plugins")
    os.makedirs(plugins, exist_ok=True)
    for lib in ["/usr/lib/x86_64-linux-gnu/gstreamer-1.0/libgstcoreelements.so",
                os.path.join(build, "gst", "libgstnoiseawareae.so"),
                os.path.join(build, "gst", "libgstcamsim.so")]:
        link = os.path.join(plugins, os.path.basename(lib))
        if os.path.lexists(link):
            os.remove(link)
        os.symlink(os.path.abspath(lib), link)
    os.environ.update({"GST_PLUGIN_SYSTEM_PATH_1_0": plugins, "GST_PLUGIN_PATH_1_0": "",
                       "GST_REGISTRY_1_0": os.path.join(plugins, "registry.bin")})
    Gst = vc.Gst
    Gst.init(None)
    desc = ("camsimsrc seed=%d scene-brightness=%g control-delay=%d exposure-time=%g gain=%g "
            "num-buffers=%d ! video/x-raw,format=GRAY8,width=%d,height=%d,framerate=%d/1 ! "
            "noiseawareae name=nae mode=control ! fakesink"
            % (SCENE_SEED, BRIGHTNESS, DELAY_FRAMES, EXPOSURE_DEFAULT_CODE * EXPOSURE_UNIT_US,
               GAIN_DEFAULT_CODE * GAIN_DB_PER_CODE, FRAMES, WIDTH, HEIGHT - STAMP_ROWS, FPS))
    print("camsimsrc: " + desc)
    pipeline = Gst.parse_launch(desc)
    bus = pipeline.get_bus()
    pipeline.set_state(Gst.State.PLAYING)
    held = None
    while True:
        m = bus.timed_pop(10 * Gst.SECOND)
        if m is None or m.type in (Gst.MessageType.EOS, Gst.MessageType.ERROR):
            break
        st = m.get_structure()
        if m.type == Gst.MessageType.ELEMENT and st.get_name() == "noiseawareae-converged":
            held = {"exposure-time": st.get_value("exposure-time"), "gain": st.get_value("gain")}
    pipeline.set_state(Gst.State.NULL)
    return held


def verify_convergence(events, build, applied=None, gain_min_db=0.0):
    """applied: the setting the camera really held (us, dB) when the element's own
    belief cannot be trusted (libcamera: no per-frame reports); else the event's.
    gain_min_db: the lowest gain the element can reach (libcamera: the camera's default)."""
    exe = os.path.join(build, "src", "tools", "nae-sim")
    converged = [f for n, f in events if n == "noiseawareae-converged"]
    if not check(converged, "the search converged"):
        return
    held = applied or converged[-1]
    t0 = time.monotonic()
    points = nae_sim(exe, "--sweep", *SWEEP, gain_min_db=gain_min_db)
    summary = points[-1]
    grid = [p for p in points if "score" in p and "sweep" not in p and p["valid"]]
    at, start = nae_sim(exe, "--score-at", "%g:%g" % (held["exposure-time"], held["gain"]),
                        "--score-at", "%g:%g" % (EXPOSURE_DEFAULT_CODE * EXPOSURE_UNIT_US,
                                                 GAIN_DEFAULT_CODE * GAIN_DB_PER_CODE),
                        "--sweep-seeds", "3", gain_min_db=gain_min_db)
    best, med = summary["best_score"], median([p["score"] for p in grid])
    bound = best - TOLERANCE * (best - med)
    print("sweep (%s, %.1f s): best %.4f at %.0f us %.1f dB, median %.4f over %d valid points"
          % (" ".join(SWEEP), time.monotonic() - t0, best, summary["best_exposure_us"],
             summary["best_gain_db"], med, len(grid)))
    check(start["score"] < bound, "the camera's power-on setting %.0f us %.1f dB scores %.4f, "
          "below the bound (so the check can fail)" % (start["exposure_us"], start["gain_db"],
                                                       start["score"]))
    check(at["score"] >= bound,
          "converged %.0f us %.1f dB scores %.4f >= best - %.0f%% of (best - median) = %.4f"
          % (held["exposure-time"], held["gain"], at["score"], 100 * TOLERANCE, bound))
    ref = camsimsrc_converged(build)
    if check(ref is not None, "camsimsrc with the same scene converged"):
        ref_at = nae_sim(exe, "--score-at", "%g:%g" % (ref["exposure-time"], ref["gain"]),
                         "--sweep-seeds", "3")[0]
        print("camsimsrc converged at %.0f us %.1f dB, score %.4f; uvcvideo %.4f (difference "
              "%.1f%% of best - median)" % (ref["exposure-time"], ref["gain"], ref_at["score"],
                                            at["score"],
                                            100 * (ref_at["score"] - at["score"]) / (best - med)))
        check(ref_at["score"] >= bound, "camsimsrc's converged setting meets the same bound")


def verify(camera_log, results_path, build):
    log = [json.loads(line) for line in open(camera_log) if line.strip()]
    res = json.load(open(results_path))
    verify_controls(log)
    verify_attribution(res["messages"], res["stamps"], [e for e in log if e.get("event") == "frame"])
    verify_convergence(res["events"], build)
    print("guest pipeline: %d frames in %.1f s" % (len(res["messages"]), res["pipeline_s"]))
    return 1 if vc.failures else 0


def main():
    if len(sys.argv) == 2 and sys.argv[1] == "camera-args":
        print(" ".join(camera_args()))
        return 0
    if len(sys.argv) == 3 and sys.argv[1] == "guest":
        return guest(sys.argv[2])
    if len(sys.argv) == 5 and sys.argv[1] == "verify":
        return verify(*sys.argv[2:])
    print(__doc__)
    return 2


if __name__ == "__main__":
    sys.exit(main())
