#!/usr/bin/env python3
"""Runs nae-score / nae-noise-eval on committed photos and bad inputs; checks output and exit codes."""
import json
import math
import os
import subprocess
import sys
import tempfile


def run(cmd):
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, timeout=120)
    return p.returncode, p.stdout, p.stderr


def fail(msg):
    print("FAIL:", msg)
    sys.exit(1)


def default_and_option(tool, img, option, value):
    """nae-score --json on img with default settings and with `option value`."""
    rc, out, err = run([tool, "--json", img])
    rc2, out2, err2 = run([tool, "--json", option, value, img])
    if rc != 0 or rc2 != 0:
        fail("%s %s: rc=%d/%d %s %s" % (option, value, rc, rc2, err, err2))
    return json.loads(out), json.loads(out2)


def check_score(tool, data):
    gray = os.path.join(data, "camera.png")
    colour = os.path.join(data, "chelsea.png")
    missing = os.path.join(data, "does-not-exist.png")
    with tempfile.NamedTemporaryFile(suffix=".png", delete=False) as f:
        f.write(b"this is not a PNG")
        garbage = f.name
    try:
        rc, out, err = run([tool, "--json", "--repeat", "3", gray, missing, garbage, colour])
    finally:
        os.unlink(garbage)
    if rc == 0:
        fail("bad files must give a non-zero exit")
    if missing not in err or garbage not in err:
        fail("stderr must name both bad files: " + err)
    lines = [json.loads(line) for line in out.splitlines() if line.strip()]
    if len(lines) != 2:
        fail("expected the two good files to be scored, got %d lines" % len(lines))
    need = ["file", "width", "height", "channels", "gradient", "entropy", "noise", "score", "mean",
            "valid", "time_ms_median"]
    for obj in lines:
        for k in need:
            if k not in obj:
                fail("missing key %s in %s" % (k, obj))
        for k in ["gradient", "entropy", "noise", "score", "mean", "time_ms_median"]:
            if not isinstance(obj[k], (int, float)) or not math.isfinite(obj[k]):
                fail("non-finite %s in %s" % (k, obj))
        if not obj["valid"] or obj["time_ms_median"] <= 0:
            fail("photo should be valid with a positive time: %s" % obj)
        want = 0.4 * obj["gradient"] + 0.6 * obj["entropy"] - 0.4 * obj["noise"]
        if abs(obj["score"] - want) > 1e-6 * max(1.0, abs(want)):
            fail("score is not eq. 9 of its terms: %s" % obj)
    if (lines[0]["file"], lines[0]["width"], lines[0]["height"], lines[0]["channels"]) != (gray, 512, 512, 1):
        fail("camera.png: %s" % lines[0])
    if (lines[1]["width"], lines[1]["height"], lines[1]["channels"]) != (451, 300, 3):
        fail("chelsea.png: %s" % lines[1])

    rc, out, _ = run([tool, "--json", "--metric", "gradient", gray])
    obj = json.loads(out)
    if rc != 0 or obj["score"] != obj["gradient"] or obj["metric"] != "gradient":
        fail("--metric gradient: rc=%d %s" % (rc, out))
    rc, _, err = run([tool, "--metric", "no-such-metric", gray])
    if rc == 0 or "no-such-metric" not in err:
        fail("unknown metric must be rejected")

    # --noise-method pca: finite noise from the PCA estimator, the other terms as masked.
    for img in (gray, colour):
        masked, pca = default_and_option(tool, img, "--noise-method", "pca")
        if masked.get("noise_method") != "masked" or pca.get("noise_method") != "pca":
            fail("noise_method field: %s / %s" % (masked, pca))
        if not math.isfinite(pca["noise"]) or pca["noise"] <= 0 or pca["noise"] == masked["noise"]:
            fail("pca noise should be finite, > 0 and its own estimate: %s vs %s" % (pca, masked))
        if pca["gradient"] != masked["gradient"] or pca["entropy"] != masked["entropy"]:
            fail("--noise-method must change the noise term only: %s vs %s" % (pca, masked))
        want = 0.4 * pca["gradient"] + 0.6 * pca["entropy"] - 0.4 * pca["noise"]
        if abs(pca["score"] - want) > 1e-6 * max(1.0, abs(want)):
            fail("pca score is not eq. 9 of its terms: %s" % pca)
    rc, out, err = run([tool, "--noise-method", "no-such-method", gray])
    if rc != 2 or "unknown noise method 'no-such-method'" not in err or out:
        fail("unknown noise method must be rejected: rc=%d %r %r" % (rc, out, err))
    rc, _, err = run([tool, gray, "--noise-method"])
    if rc != 2 or "needs a value" not in err:
        fail("--noise-method without a value must be rejected: rc=%d %r" % (rc, err))

    # --reference matlab: the authors' rules (borders in, N-1 std), so gradient and
    # noise move a little, entropy (all pixels either way) does not; eq. 9 still holds.
    for img in (gray, colour):
        default, ref = default_and_option(tool, img, "--reference", "matlab")
        if default.get("reference") != "default" or ref.get("reference") != "matlab":
            fail("reference field: %s / %s" % (default, ref))
        for term in ("gradient", "noise"):
            d = abs(ref[term] - default[term]) / default[term]
            if not 0 < d < 0.05:
                fail("--reference matlab %s should differ from the default by 0..5 %%: %s vs %s"
                     % (term, ref, default))
        if abs(ref["entropy"] - default["entropy"]) > 1e-4:
            fail("--reference matlab entropy should match: %s vs %s" % (ref, default))
        want = 0.4 * ref["gradient"] + 0.6 * ref["entropy"] - 0.4 * ref["noise"]
        if abs(ref["score"] - want) > 1e-6 * max(1.0, abs(want)):
            fail("matlab score is not eq. 9 of its terms: %s" % ref)
    rc, out, err = run([tool, "--reference", "octave", gray])
    if rc != 2 or "unknown reference 'octave'" not in err or out:
        fail("unknown reference must be rejected: rc=%d %r %r" % (rc, out, err))
    rc, out, err = run([tool, "--reference", "matlab", "--noise-method", "pca", gray])
    if rc != 2 or "reference=matlab" not in err or out:
        fail("matlab reference with pca must be rejected: rc=%d %r %r" % (rc, out, err))


def check_noise_eval(tool, data):
    imgs = [os.path.join(data, n) for n in ("camera.png", "coins.png", "coffee.png")]
    rc, out, err = run([tool] + imgs)
    if rc != 0:
        fail("nae-noise-eval rc=%d %s" % (rc, err))
    rows = {}
    for line in out.splitlines():
        if line.startswith("| masked") or line.startswith("| Immerkaer"):
            cells = [c.strip() for c in line.strip("|").split("|")]
            rows[cells[0].split()[0]] = [float(c) for c in cells[1:]]
    if set(rows) != {"masked", "Immerkaer"}:
        fail("table rows missing: " + out)
    # On smooth photos the masked estimator must beat whole-image Immerkaer at every sigma.
    for col in (2, 5, 8):  # MSE columns
        if not rows["masked"][col] < rows["Immerkaer"][col]:
            fail("masked MSE not below whole-image MSE: " + out)

    # --reference matlab names its masked row and keeps it ahead of whole-image Immerkaer.
    rc, out, err = run([tool, "--reference", "matlab"] + imgs)
    lines = [l for l in out.splitlines() if l.startswith("| masked (MATLAB reference)")]
    if rc != 0 or len(lines) != 1:
        fail("nae-noise-eval --reference matlab: rc=%d %s %s" % (rc, out, err))
    cells = [float(c) for c in lines[0].strip("|").split("|")[1:]]
    for col in (2, 5, 8):
        if not cells[col] < rows["Immerkaer"][col]:
            fail("MATLAB masked MSE not below whole-image MSE: " + out)
    rc, _, err = run([tool, "--reference", "octave"] + imgs)
    if rc != 2 or "unknown reference" not in err:
        fail("nae-noise-eval: unknown reference must be rejected: rc=%d %r" % (rc, err))


def main():
    score, noise_eval, data = sys.argv[1:4]
    check_score(score, data)
    check_noise_eval(noise_eval, data)
    print("ok")


if __name__ == "__main__":
    main()
