"""The report's figures (matplotlib, Agg). Each function takes a ResultFolder (and a camera), draws
one figure and saves it as PNG; it returns the file name, or None when the data for it are absent."""
import math
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Circle, Rectangle  # noqa: E402

import turntable_calibration_py as tcp  # noqa: E402

from . import geometry  # noqa: E402

DPI = 100
OUTLIER = "#d62728"
_CAMERA_COLOURS = ["#1f77b4", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#17becf", "#e377c2", "#7f7f7f"]


def camera_colour(index):
    return _CAMERA_COLOURS[index % len(_CAMERA_COLOURS)]


def _save(fig, out_dir, name):
    path = os.path.join(out_dir, name)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return name


def nice_number(x):
    """The 1-2-5 number nearest to x (x > 0)."""
    if not x > 0 or not math.isfinite(x):
        return 1.0
    e = math.floor(math.log10(x))
    f = x / 10 ** e
    for n in (1.0, 2.0, 5.0, 10.0):
        if f <= n * 1.5 or n == 10.0:
            return n * 10 ** e
    return 10.0 ** (e + 1)


def _image_axes(ax, camera):
    ax.add_patch(Rectangle((0, 0), camera.width, camera.height, fill=False, ec="0.3", lw=1.0))
    pad = 0.02 * camera.width
    ax.set_xlim(-pad, camera.width + pad)
    ax.set_ylim(camera.height + pad, -pad)
    ax.set_aspect("equal")
    ax.set_xlabel("u (px)")
    ax.set_ylabel("v (px)")


def error_scatter(result, cam_index, out_dir):
    """The paper's Fig. 4: reprojection errors (projected - observed) of every corner of one camera."""
    cam = result.cameras[cam_index]
    rows = result.camera_corners(cam.name)
    if len(rows) == 0:
        return None
    du, dv, out = rows[:, 4], rows[:, 5], rows[:, 6] > 0.5
    inl = ~out
    r = np.hypot(du, dv)
    rms = math.sqrt(np.mean(r[inl] ** 2)) if inl.any() else float("nan")
    lim = 1.15 * (np.percentile(r[inl], 99.5) if inl.any() else r.max())
    lim = max(lim, 1e-3)
    fig, ax = plt.subplots(figsize=(6.4, 6.4))
    ax.scatter(du[inl], dv[inl], s=7, color=camera_colour(cam_index), alpha=0.6, lw=0, label="corners (%d)" % inl.sum())
    if out.any():
        # Outliers far outside the inlier cloud are pinned to the edge of the plot, pointing outwards.
        clip = lim * 0.97
        f = np.minimum(1.0, clip / np.maximum(np.abs(du[out]), np.abs(dv[out])).clip(1e-12))
        ax.scatter(du[out] * f, dv[out] * f, s=40, marker="x", color=OUTLIER, lw=1.5,
                   label="outliers (%d, max %.2f px; beyond the axes: pinned to the edge)" % (out.sum(), r[out].max()))
    for k, style in ((1, "--"), (3, ":")):
        if math.isfinite(rms) and k * rms < lim:
            ax.add_patch(Circle((0, 0), k * rms, fill=False, ls=style, ec="0.2", lw=1.0))
            ax.annotate("%d x RMS" % k if k > 1 else "RMS %.3f px" % rms, (k * rms * 0.707, -k * rms * 0.707),
                        xytext=(3, -3), textcoords="offset points", fontsize=9, color="0.2",
                        bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.8))
    ax.axhline(0, color="0.7", lw=0.8)
    ax.axvline(0, color="0.7", lw=0.8)
    ax.set_xlim(-lim, lim)
    ax.set_ylim(lim, -lim)
    ax.set_aspect("equal")
    ax.set_xlabel("error in u (px)")
    ax.set_ylabel("error in v (px)")
    ax.set_title("%s: reprojection errors (projected - detected)\n%d corners in %d images, inlier RMS %.3f px"
                 % (cam.name, len(rows), len(np.unique(rows[:, 0])), rms), fontsize=11)
    ax.legend(loc="upper right", fontsize=8, framealpha=0.9)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    return _save(fig, out_dir, "%s_errors.png" % cam.name)


MAX_SINGLE_ARROWS = 1200


def residual_vectors(result, cam_index, out_dir):
    """Residual vectors drawn over the image frame, magnified, with a scale bar. With many corners
    (more than MAX_SINGLE_ARROWS) single arrows would hide each other: then the mean residual of
    each cell of a grid is drawn, which shows what matters there, a systematic pattern."""
    cam = result.cameras[cam_index]
    rows = result.camera_corners(cam.name)
    if len(rows) == 0:
        return None
    u, v, du, dv, out = rows[:, 2], rows[:, 3], rows[:, 4], rows[:, 5], rows[:, 6] > 0.5
    r = np.hypot(du, dv)
    inl = ~out
    binned = inl.sum() > MAX_SINGLE_ARROWS
    if binned:
        nx = 24
        ny = max(1, int(round(nx * cam.height / cam.width)))
        ix = np.clip((u[inl] / cam.width * nx).astype(int), 0, nx - 1)
        iy = np.clip((v[inl] / cam.height * ny).astype(int), 0, ny - 1)
        cell = iy * nx + ix
        count = np.bincount(cell, minlength=nx * ny)
        keep = count >= 3
        mu = np.bincount(cell, du[inl], nx * ny)[keep] / count[keep]
        mv = np.bincount(cell, dv[inl], nx * ny)[keep] / count[keep]
        cells = np.nonzero(keep)[0]
        au, av = (cells % nx + 0.5) * cam.width / nx, (cells // nx + 0.5) * cam.height / ny
        typical = np.percentile(np.hypot(mu, mv), 95) if len(mu) else 1.0
        # the longest usual arrow spans about 80 % of a cell
        scale = nice_number(0.8 * cam.width / nx / max(typical, 1e-6))
    else:
        au, av, mu, mv = u[inl], v[inl], du[inl], dv[inl]
        typical = np.percentile(r[inl], 95) if inl.any() else r.max()
        # Magnify so that a typical (95th percentile) residual is drawn 4 % of the image width long.
        scale = nice_number(0.04 * cam.width / max(typical, 1e-6))
    fig, ax = plt.subplots(figsize=(10.0, 10.0 * cam.height / cam.width + 0.6))
    _image_axes(ax, cam)
    if binned:
        ax.scatter(u[inl], v[inl], s=1, color="0.8", lw=0, zorder=1)
    ax.quiver(au, av, mu * scale, mv * scale, angles="xy", scale_units="xy", scale=1.0,
              color=camera_colour(cam_index), width=0.0025 if binned else 0.0018, headwidth=3.5, headlength=4,
              zorder=2)
    if out.any():
        # Outlier arrows are shortened to at most 6 % of the image width, their length written beside.
        longest = 0.06 * cam.width
        f = np.minimum(1.0, longest / np.maximum(r[out] * scale, 1e-9))
        ax.quiver(u[out], v[out], du[out] * scale * f, dv[out] * scale * f, angles="xy", scale_units="xy",
                  scale=1.0, color=OUTLIER, width=0.003, headwidth=3.5, headlength=4, zorder=4)
        ax.scatter(u[out], v[out], s=30, facecolor="none", edgecolor=OUTLIER, lw=1.2,
                   label="outliers (%d; arrows shortened, length in px)" % out.sum())
        for k in np.nonzero(out)[0][:40]:
            ax.annotate("%.1f px" % r[k], (u[k], v[k]), xytext=(5, 5), textcoords="offset points",
                        fontsize=8, color=OUTLIER, zorder=5,
                        bbox=dict(boxstyle="round,pad=0.15", fc="white", ec=OUTLIER, alpha=0.9))
        ax.legend(loc="upper right", fontsize=9)
    # Scale bar at the lower left, inside the frame.
    bar_px = nice_number(typical)
    x0, y0 = 0.04 * cam.width, 0.94 * cam.height
    ax.add_patch(Rectangle((x0 - 0.01 * cam.width, y0 - 0.05 * cam.height), bar_px * scale + 0.02 * cam.width,
                           0.08 * cam.height, color="white", alpha=0.85, zorder=3))
    ax.plot([x0, x0 + bar_px * scale], [y0, y0], color="k", lw=3, zorder=4)
    ax.text(x0, y0 - 0.015 * cam.height, "%g px error (arrows magnified %g x)" % (bar_px, scale),
            fontsize=9, va="bottom", zorder=4)
    what = ("mean residual of each cell (%d corners; grey dots: the corners)" % inl.sum() if binned
            else "residual vectors (projected - detected)")
    ax.set_title("%s: %s, magnified %g x" % (cam.name, what, scale), fontsize=11)
    fig.tight_layout()
    return _save(fig, out_dir, "%s_residual_vectors.png" % cam.name)


def coverage_cells(camera):
    """Grid of roughly square cells, about 16 across the image width."""
    nx = 16
    ny = max(1, int(round(nx * camera.height / camera.width)))
    return nx, ny


def coverage_fraction(result, cam_index):
    """Fraction of coverage cells with at least one detected corner (None without observations)."""
    cam = result.cameras[cam_index]
    uv = camera_uv(result, cam.name)
    if uv is None or len(uv) == 0:
        return None
    nx, ny = coverage_cells(cam)
    H, _, _ = np.histogram2d(uv[:, 0], uv[:, 1], bins=[nx, ny], range=[[0, cam.width], [0, cam.height]])
    return float((H > 0).mean())


def camera_uv(result, name):
    obs = [o for o in result.observations if o["camera"] == name]
    if obs:
        return np.concatenate([o["corners"] for o in obs])
    rows = result.camera_corners(name)
    return rows[:, 2:4] if len(rows) else None


def coverage_map(result, cam_index, out_dir):
    """Where in the image corners were observed: corners per cell, empty cells grey."""
    cam = result.cameras[cam_index]
    uv = camera_uv(result, cam.name)
    if uv is None or len(uv) == 0:
        return None
    nx, ny = coverage_cells(cam)
    H, xe, ye = np.histogram2d(uv[:, 0], uv[:, 1], bins=[nx, ny], range=[[0, cam.width], [0, cam.height]])
    fig, ax = plt.subplots(figsize=(10.0, 10.0 * cam.height / cam.width + 0.6))
    masked = np.ma.masked_equal(H.T, 0)
    cmap = plt.get_cmap("viridis").copy()
    cmap.set_bad("0.85")
    im = ax.imshow(masked, cmap=cmap, extent=[0, cam.width, cam.height, 0], origin="upper", interpolation="nearest")
    ax.scatter(uv[:, 0], uv[:, 1], s=2, color="white", alpha=0.6, lw=0)
    _image_axes(ax, cam)
    for x in xe:
        ax.axvline(x, color="white", lw=0.3)
    for y in ye:
        ax.axhline(y, color="white", lw=0.3)
    cb = fig.colorbar(im, ax=ax, fraction=0.03, pad=0.02)
    cb.set_label("corners per cell")
    frac = float((H > 0).mean())
    ax.set_title("%s: coverage, %d corners; %.0f %% of the %d x %d cells hold a corner (grey = none)"
                 % (cam.name, len(uv), 100 * frac, nx, ny), fontsize=11)
    fig.tight_layout()
    return _save(fig, out_dir, "%s_coverage.png" % cam.name)


def projection_uncertainty_map(result, cam_index, out_dir, limit_px=0.1):
    """The 1-sigma of the projection over the image (calibration.yaml's projection_uncertainty,
    computed by the core from the full covariance), with the observed region (the hull of the
    detected corners) outlined and the limit drawn as a contour. None without the grid."""
    cam = result.cameras[cam_index]
    pu = getattr(cam, "projection_uncertainty", None)
    if not pu:
        return None
    u = np.asarray(pu["u"], dtype=float)
    v = np.asarray(pu["v"], dtype=float)
    S = np.array([[np.nan if x is None else float(x) for x in row] for row in pu["sigma_px"]])
    fig, ax = plt.subplots(figsize=(10.0, 10.0 * cam.height / cam.width + 0.6))
    finite = S[np.isfinite(S)]
    lo = max(1e-4, float(finite.min())) if finite.size else 1e-3
    hi = max(lo * 1.01, float(finite.max())) if finite.size else 1.0
    from matplotlib.colors import LogNorm
    im = ax.pcolormesh(u, v, np.ma.masked_invalid(S), shading="gouraud", cmap="magma", norm=LogNorm(lo, hi))
    if finite.size and lo < limit_px < hi:
        cs = ax.contour(u, v, np.ma.masked_invalid(S), levels=[limit_px], colors="cyan", linewidths=1.5)
        ax.clabel(cs, fmt="%g px", fontsize=9)
    uv = camera_uv(result, cam.name)
    if uv is not None and len(uv) >= 3:
        import cv2
        hull = cv2.convexHull(np.asarray(uv, dtype=np.float32)).reshape(-1, 2)
        hull = np.concatenate([hull, hull[:1]])
        ax.plot(hull[:, 0], hull[:, 1], color="white", lw=1.5, ls="--", label="observed region")
        ax.legend(loc="lower right", fontsize=9)
    _image_axes(ax, cam)
    cb = fig.colorbar(im, ax=ax, fraction=0.03, pad=0.02)
    cb.set_label("1-sigma of the projection, px")
    ax.set_title("%s: projection uncertainty of a point %.2f m away (max %.3g px; cyan: %g px)"
                 % (cam.name, float(pu["distance_m"]), hi, limit_px), fontsize=11)
    fig.tight_layout()
    return _save(fig, out_dir, "%s_projection_uncertainty.png" % cam.name)


def image_rms_bars(result, out_dir):
    """RMS residual of every image, grouped by camera; outlier images (and images with outlier
    corners) marked."""
    if not result.images:
        return None
    names = [c.name for c in result.cameras]
    images = sorted(result.images, key=lambda im: (names.index(im["camera"]) if im["camera"] in names else 99,
                                                    float(im.get("stamp", 0.0))))
    n = len(images)
    rms = np.array([float(im["rms_px"]) for im in images])
    mx = np.array([float(im.get("max_px", np.nan)) for im in images])
    bad = np.array([bool(im.get("outlier", False)) for im in images])
    # Images holding outlier corners (from residuals.yaml's corner rows)
    obs_images = {}
    if len(result.corners) and result.observations:
        for k in np.unique(result.corners[result.corners[:, 6] > 0.5, 0].astype(int)):
            obs_images[result.observations[k]["image"]] = obs_images.get(result.observations[k]["image"], 0) + 1
    has_out = np.array([im["image"] in obs_images for im in images])
    colours = [camera_colour(names.index(im["camera"])) if im["camera"] in names else "0.5" for im in images]
    fig, ax = plt.subplots(figsize=(max(8.0, min(20.0, 0.28 * n + 2)), 5.0))
    x = np.arange(n)
    bars = ax.bar(x, rms, color=colours, width=0.8)
    for i in np.nonzero(bad)[0]:
        bars[i].set_color(OUTLIER)
        bars[i].set_hatch("//")
    top = np.nanmax(np.concatenate([rms, mx[np.isfinite(mx)]])) if n else 1.0
    ylim = top * 1.15
    # Clip extreme max values so the bars stay readable; the clipped ones are labelled.
    cap = max(4.0 * np.nanpercentile(rms, 90), 1e-6)
    if top > cap * 1.15:
        ylim = cap * 1.15
    ax.scatter(x, np.minimum(mx, ylim * 0.98), marker="_", s=60, color="k", zorder=3, label="largest corner error")
    for i in np.nonzero(mx > ylim)[0]:
        ax.annotate("%.1f" % mx[i], (x[i], ylim * 0.98), xytext=(0, -12), textcoords="offset points",
                    ha="center", fontsize=7)
    ylim *= 1.08
    for i in np.nonzero(has_out)[0]:
        tip = mx[i] if math.isfinite(mx[i]) else rms[i]
        ax.scatter([x[i]], [min(tip, ylim * 0.9) + 0.05 * ylim], marker="v", s=50, color=OUTLIER, zorder=4)
    ax.axhline(result.rms_px, color="0.3", ls="--", lw=1, label="overall RMS %.3f px" % result.rms_px)
    ax.set_ylim(0, ylim)
    step = max(1, int(math.ceil(n / 60.0)))
    ax.set_xticks(x[::step])
    ax.set_xticklabels([images[i]["image"] for i in range(0, n, step)], rotation=90, fontsize=7)
    ax.set_xlim(-0.8, n - 0.2)
    ax.set_ylabel("RMS reprojection error (px)")
    from matplotlib.patches import Patch
    from matplotlib.lines import Line2D
    handles = [Patch(color=camera_colour(i), label=c) for i, c in enumerate(names)]
    handles.append(Patch(facecolor=OUTLIER, hatch="//", label="outlier image"))
    handles.append(Line2D([], [], marker="v", color=OUTLIER, ls="", label="image has outlier corners"))
    handles.append(Line2D([], [], marker="_", color="k", ls="", markersize=10, label="largest corner error"))
    handles.append(Line2D([], [], color="0.3", ls="--", label="overall RMS %.3f px" % result.rms_px))
    ax.legend(handles=handles, fontsize=8, loc="lower center", bbox_to_anchor=(0.5, 1.01),
              ncol=min(6, len(handles)), frameon=False)
    fig.suptitle("RMS reprojection error per image (%d images)" % n, fontsize=11)
    ax.grid(True, axis="y", alpha=0.3)
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    return _save(fig, out_dir, "image_rms.png")


def turntable_poses(result, out_dir):
    """The grid of turntable angles at which each camera saw the board, coloured by image RMS."""
    if not result.observations:
        return None
    rms_of = {im["image"]: float(im["rms_px"]) for im in result.images}
    bad_of = {im["image"]: bool(im.get("outlier", False)) for im in result.images}
    cams = [c.name for c in result.cameras if any(o["camera"] == c.name for o in result.observations)]
    if not cams:
        return None
    all_rms = [v for v in rms_of.values() if math.isfinite(v)]
    vmax = max(all_rms) if all_rms else 1.0
    vmin = min(all_rms) if all_rms else 0.0
    fig, axes = plt.subplots(1, len(cams), figsize=(4.8 * len(cams) + 1.2, 5.0), squeeze=False)
    sc = None
    for ax, name in zip(axes[0], cams):
        obs = [o for o in result.observations if o["camera"] == name]
        outer = np.degrees([o["outer"] for o in obs])
        inner = np.degrees([o["inner"] for o in obs])
        rms = np.array([rms_of.get(o["image"], np.nan) for o in obs])
        if np.isfinite(rms).any():
            sc = ax.scatter(outer, inner, c=rms, cmap="plasma", vmin=vmin, vmax=vmax, s=90, edgecolor="k", lw=0.5,
                            zorder=3)
        else:  # no residuals (a failed calibration): the poses only
            ax.scatter(outer, inner, color=camera_colour([c.name for c in result.cameras].index(name)), s=90,
                       edgecolor="k", lw=0.5, zorder=3)
        bad = np.array([bad_of.get(o["image"], False) for o in obs])
        if bad.any():
            ax.scatter(outer[bad], inner[bad], s=260, facecolor="none", edgecolor=OUTLIER, lw=2, zorder=4,
                       label="outlier image")
            ax.legend(fontsize=8, loc="upper right")
        ax.plot(outer, inner, color="0.75", lw=0.8, zorder=1)  # capture order
        span = max(np.ptp(outer), np.ptp(inner), 1.0)
        co, ci = 0.5 * (outer.max() + outer.min()), 0.5 * (inner.max() + inner.min())
        half = 0.5 * span + 0.15 * span + 0.5
        ax.set_xlim(co - half, co + half)
        ax.set_ylim(ci - half, ci + half)
        ax.set_aspect("equal")
        ax.set_xlabel("outer angle (deg, about base Y)")
        ax.set_ylabel("inner angle (deg, about platform X)")
        ax.set_title("%s: %d poses" % (name, len(obs)), fontsize=11)
        ax.grid(True, alpha=0.3)
    if sc is not None:
        cb = fig.colorbar(sc, ax=list(axes[0]), fraction=0.03, pad=0.03)
        cb.set_label("image RMS (px)")
    fig.suptitle("Turntable poses of the capture grid (line: capture order)", fontsize=12)
    return _save(fig, out_dir, "turntable_poses.png")


def _set_equal_3d(ax, pts):
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    c = 0.5 * (lo + hi)
    half = 0.5 * max(hi - lo) * 1.05
    ax.set_xlim(c[0] - half, c[0] + half)
    ax.set_ylim(c[1] - half, c[1] + half)
    ax.set_zlim(c[2] - half, c[2] + half)
    ax.set_box_aspect((1, 1, 1))


def _up(P):
    """Base coordinates (N x 3) -> plot coordinates (x = base X, y = base Z forward, z = -base Y up):
    the base's Y axis points down (optical convention), matplotlib's z up."""
    P = np.atleast_2d(P)
    return np.stack([P[:, 0], P[:, 2], -P[:, 1]], axis=1)


def _line3(ax, P, **kw):
    Q = _up(P)
    return ax.plot(Q[:, 0], Q[:, 1], Q[:, 2], **kw)


def _ray_to_plane(o, d, T_plane):
    """Point where the ray o + t d meets the z = 0 plane of T_plane (None if parallel or behind)."""
    n, p0 = T_plane[:3, 2], T_plane[:3, 3]
    den = float(n @ d)
    if abs(den) < 1e-9:
        return None
    t = float(n @ (p0 - o)) / den
    return o + t * d if t > 0 else None


def rig_sketch(result, out_dir):
    """The rig in turntable_base: 3D view (left) and top view (right). Turntable axes, each camera's
    frustum at zero angles (solid), its optical axis at the centre of its capture grid (dashed, to
    the board), and the boards."""
    tt = {e.name: e.value for e in result.turntable if e.observable}
    kin = tcp.TurntableErrorModel(non_orthogonality=tt.get("non_orthogonality", 0.0),
                                  axis_offset=tt.get("axis_offset", 0.0),
                                  outer_scale=tt.get("outer_scale", 0.0), inner_scale=tt.get("inner_scale", 0.0))
    fig = plt.figure(figsize=(14, 7))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    top = fig.add_subplot(1, 2, 2)
    pts = [np.zeros((1, 3))]
    reach = max([np.linalg.norm(b.T_base_board[:3, 3]) for b in result.boards] or [0.5])
    for b in result.boards:
        o = tcp.transformPoints(b.T_base_board, b.outline())
        for a, e in b.grid_lines():
            _line3(ax, tcp.transformPoints(b.T_base_board, [a, e]), color="0.65", lw=0.5)
        _line3(ax, o, color="k", lw=2.0)
        q = _up(o[3:4])[0]
        ax.text(q[0], q[1], q[2], " board %s" % b.name, fontsize=9)
        top.plot(o[:, 0], o[:, 2], color="k", lw=3)
        top.annotate("board %s" % b.name, (o[:, 0].mean(), o[:, 2].max()), xytext=(0, 6),
                     textcoords="offset points", ha="center", fontsize=9)
        pts.append(o)
    axis_len = 0.2 * reach
    T0 = tcp.platformPose(0.0, 0.0, kin)
    outer_axis = np.array([[0, -axis_len, 0], [0, axis_len, 0]])
    inner_axis = np.array([T0[:3, 3] - axis_len * T0[:3, 0], T0[:3, 3] + axis_len * T0[:3, 0]])
    _line3(ax, outer_axis, color="#555555", lw=3, label="outer axis (base Y)")
    _line3(ax, inner_axis, color="#aa7700", lw=3, label="inner axis (platform X at zero angles)")
    top.plot([0], [0], marker="o", color="#555555", ms=9, ls="", label="outer axis (base Y, seen end-on)")
    top.plot(inner_axis[:, 0], inner_axis[:, 2], color="#aa7700", lw=3, label="inner axis (platform X)")
    pts.extend([outer_axis, inner_axis])
    depth = 0.15 * reach
    for i, cam in enumerate(result.cameras):
        col = camera_colour(i)
        T_B_C = T0 @ cam.T_platform_camera
        apex, outline, corners = geometry.frustum(cam, depth)
        o = tcp.transformPoints(T_B_C, apex[None])[0]
        ol, co = tcp.transformPoints(T_B_C, outline), tcp.transformPoints(T_B_C, corners)
        _line3(ax, ol, color=col, lw=1.8, label="%s, frustum at zero angles" % cam.name)
        for c in co:
            _line3(ax, np.array([o, c]), color=col, lw=1.2)
        # optical axis (z) and x of the camera frame
        _line3(ax, np.array([o, o + 0.6 * depth * T_B_C[:3, 0]]), color="r", lw=1.5)
        q = _up(o[None])[0]
        ax.text(q[0], q[1], q[2] - 0.03 * reach, cam.name, fontsize=9, color=col)
        top.plot(ol[:, 0], ol[:, 2], color=col, lw=1.5, label="%s, frustum at zero angles" % cam.name)
        for c in co:
            top.plot([o[0], c[0]], [o[2], c[2]], color=col, lw=1.0)
        top.annotate(cam.name, (o[0], o[2]), xytext=(8, -14 - 11 * (i % 3)), textcoords="offset points", fontsize=9,
                     color=col, bbox=dict(boxstyle="round,pad=0.1", fc="white", ec="none", alpha=0.8))
        pts.extend([o[None], ol])
        obs = [ob for ob in result.observations if ob["camera"] == cam.name]
        if obs and result.boards:
            outer = float(np.mean([ob["outer"] for ob in obs]))
            inner = float(np.mean([ob["inner"] for ob in obs]))
            Tg = tcp.platformPose(outer, inner, kin) @ cam.T_platform_camera
            hit = _ray_to_plane(Tg[:3, 3], Tg[:3, 2], result.boards[0].T_base_board)
            if hit is not None and np.linalg.norm(hit - Tg[:3, 3]) < 3 * reach:
                label = "%s optical axis at its grid centre (%.0f, %.0f) deg" % (
                    cam.name, round(math.degrees(outer)) + 0.0, round(math.degrees(inner)) + 0.0)
                _line3(ax, np.array([Tg[:3, 3], hit]), color=col, lw=1.0, ls="--", label=label)
                top.plot([Tg[0, 3], hit[0]], [Tg[2, 3], hit[2]], color=col, lw=1.0, ls="--", label=label)
                pts.append(hit[None])
    P = _up(np.concatenate(pts))
    _set_equal_3d(ax, P)
    ax.set_xlabel("base X (m)")
    ax.set_ylabel("base Z (m), forward")
    ax.set_zlabel("-base Y (m), up")
    ax.view_init(elev=22, azim=-62)
    ax.set_title("3D view (camera x axes red)", fontsize=11)
    Q = np.concatenate(pts)
    top.set_aspect("equal", adjustable="datalim")
    pad = 0.08 * reach
    top.set_xlim(Q[:, 0].min() - pad, Q[:, 0].max() + pad)
    top.set_ylim(Q[:, 2].min() - pad, Q[:, 2].max() + 2 * pad)
    top.set_xlabel("base X (m)")
    top.set_ylabel("base Z (m), forward")
    top.grid(True, alpha=0.3)
    top.set_title("top view (looking down the outer axis)", fontsize=11)
    handles, labels = top.get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=3, fontsize=8, frameon=False)
    fig.suptitle("The rig in turntable_base", fontsize=12)
    fig.tight_layout(rect=(0, 0.08, 1, 0.96))
    return _save(fig, out_dir, "rig_3d.png")
