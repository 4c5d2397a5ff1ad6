"""Predicted against obtained: the 1-sigma the sweep was planned for (predicted.yaml, written by
sweep_planner's plan_sweep / the sequencer's --predict before the first capture) beside the 1-sigma
the calibration reports."""
import html
import math
import os

import yaml

ARCSEC = math.pi / (180.0 * 3600.0)


def find_predicted(directory, explicit=None):
    """The predicted.yaml to use: `explicit`, else DIR/predicted.yaml, else None."""
    if explicit:
        return explicit
    p = os.path.join(directory, "predicted.yaml")
    return p if os.path.isfile(p) else None


def load_predicted(path):
    with open(path) as f:
        doc = yaml.safe_load(f)
    if not isinstance(doc, dict) or "camera_to_camera" not in doc:
        raise ValueError("%s: not a predicted.yaml (no camera_to_camera)" % path)
    return doc


def _f(v, fmt):
    return "n/a" if v is None or (isinstance(v, float) and not math.isfinite(v)) else fmt % v


def _ratio(obt, pred):
    if obt is None or pred is None or not pred or not math.isfinite(obt):
        return "n/a"
    return "%.2f" % (obt / pred)


def section(result, doc, path):
    """HTML of the comparison (tables: camera pairs, then intrinsics)."""
    out = ["<h2>Predicted before the sweep against obtained</h2>",
           "<p>Predicted from <code>%s</code> (plan %s, %s poses, assumed corner noise %s px) on the nominal rig; "
           "obtained = the 1-sigma this calibration reports (estimated corner noise %.3f px). A ratio near 1 "
           "means the sweep delivered what was planned; the ratio of the noises explains most of a "
           "difference.</p>"
           % (html.escape(path), html.escape(str(doc.get("plan", {}).get("kind", "?"))),
              html.escape(str(doc.get("plan", {}).get("num_poses", "?"))),
              html.escape(str(doc.get("corner_sigma_px", "?"))), result.sigma0_px)]
    rows = []
    for p in doc.get("camera_to_camera") or []:
        rel = next((r for r in result.relative if r.source == p["from"] and r.target == p["to"]), None)
        for i, ax in enumerate("xyz"):
            pr = p["rotation_sigma_arcsec"][i]
            ob = rel.rotation_sigma[i] / ARCSEC if rel is not None else None
            rows.append(["%s &rarr; %s" % (p["from"], p["to"]), "rotation %s (arcsec)" % ax, _f(pr, "%.2f"),
                         _f(ob, "%.2f"), _ratio(ob, pr)])
        for i, ax in enumerate("xyz"):
            pr = p["translation_sigma_mm"][i]
            ob = rel.translation_sigma[i] * 1e3 if rel is not None else None
            rows.append(["%s &rarr; %s" % (p["from"], p["to"]), "translation %s (mm)" % ax, _f(pr, "%.4f"),
                         _f(ob, "%.4f"), _ratio(ob, pr)])
    for cam in result.cameras:
        pc = (doc.get("cameras") or {}).get(cam.name, {}).get("intrinsics_sigma", {})
        for e in cam.intrinsics:
            if e.name in pc:
                rows.append([cam.name, e.name, _f(pc[e.name], "%.4g"), _f(e.sigma, "%.4g"), _ratio(e.sigma, pc[e.name])])
    h = "".join("<th>%s</th>" % x for x in ["", "quantity", "predicted 1-sigma", "obtained 1-sigma", "obtained / predicted"])
    body = "".join("<tr>%s</tr>" % "".join("<td>%s</td>" % c for c in r) for r in rows)
    out.append("<table><tr>%s</tr>%s</table>" % (h, body))
    return "\n".join(out)
