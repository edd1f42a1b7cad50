"""Fig. 4c for pixels: the frame with its self regions tinted, and the evidence over time."""

from __future__ import annotations

import numpy as np

#: Tint of self regions (RGB, 0-1) and its opacity.
SELF_TINT = (0.9, 0.15, 0.1)
TINT_ALPHA = 0.55


def draw_segmentation(segmentation, title: str | None = None):
    """Draw a :class:`thomas.selfdetect.segmentation.Segmentation`.

    Left: the last analysed frame (grey) with the self mask tinted and the regions that BH declared
    but the clean-up dropped outlined.  Right: regions declared self at each look (cleaned mask and
    BH set) and the median -log10 p over the final self regions.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    results = segmentation.results
    frame = segmentation.frame.astype(float) / 255.0
    height, width = frame.shape
    mask = results.pixel_mask(height, width)
    image = np.repeat(frame[..., None], 3, axis=2)
    image[mask] = (1 - TINT_ALPHA) * image[mask] + TINT_ALPHA * np.asarray(SELF_TINT)
    figure = Figure(figsize=(11, 4.2), layout="constrained")
    left, right = figure.subplots(1, 2, width_ratios=(1.35, 1))
    left.imshow(image, interpolation="nearest")
    left.set_axis_off()
    left.set_title(f"self regions: {int(results.mask.sum())} of {results.mask.size} "
                   f"({results.patch_px * segmentation.info.downscale} px squares)")
    times = results.look_times_s
    if times.size:
        right.step(times, results.look_masks.reshape(times.size, -1).sum(axis=1), where="post",
                   label="self regions (mask)", color="tab:red")
        final = results.mask.ravel()
        if final.any():
            evidence = -np.log10(np.maximum(results.look_p_values.reshape(times.size, -1)[:, final], 1e-12))
            axis = right.twinx()
            axis.plot(times, np.median(evidence, axis=1), color="tab:blue", marker="o", ms=3,
                      label="median -log10 p, final self regions")
            axis.set_ylabel("median -log10 p", color="tab:blue")
        right.set_xlabel("video time (s)")
        right.set_ylabel("regions declared self", color="tab:red")
        right.legend(loc="upper left", fontsize=8)
    else:
        right.text(0.5, 0.5, "no look (video shorter than the first look)", ha="center", transform=right.transAxes)
    right.set_title("evidence over time")
    if title:
        figure.suptitle(title)
    return figure
