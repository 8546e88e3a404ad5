"""1-D histogram peaks: the tool the thesis uses for planes, made smooth and robust."""
from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter1d


def smoothed_histogram(values, bin_width, smooth, weights=None, lo=None, hi=None):
    v = np.asarray(values, float)
    lo = v.min() if lo is None else lo
    hi = v.max() if hi is None else hi
    edges = np.arange(lo - 3 * bin_width, hi + 4 * bin_width, bin_width)
    counts, edges = np.histogram(v, bins=edges, weights=weights)
    return gaussian_filter1d(counts.astype(float), smooth), (edges[:-1] + edges[1:]) / 2


def peaks(values, bin_width, smooth, min_share=0.05, min_count=0.0, weights=None) -> list[float]:
    """Centres of local maxima holding at least `min_share` of the highest peak."""
    if len(values) == 0:
        return []
    h, centres = smoothed_histogram(values, bin_width, smooth, weights)
    is_peak = (h >= np.roll(h, 1)) & (h > np.roll(h, -1)) & (h > 0)
    top = h.max()
    # Peak height counts points over about one smoothing width.
    keep = is_peak & (h >= min_share * top) & (h * np.sqrt(2 * np.pi) * smooth >= min_count)
    return [float(c) for c in centres[keep]]
