"""Applications of the lifting scheme: distances, compression, denoising (fixed and automatic), noise,
baselines (classical and automatic); and the conditioning of marker data: NaN-aware filters for every
signal (:mod:`~mocapflow.analysis.filters`) and gap filling (:mod:`~mocapflow.analysis.gapfill`).

Each module is a plain library, usable from a notebook without any graph: the lifting-scheme ones on
``(..., N, 4)`` quaternion arrays (time on axis -2), the conditioning ones on arrays with a rate or on
markers, channels and analogs.
"""

from mocapflow.analysis.auto_baselines import (butterworth_oracle, butterworth_winter, gcv_spline,
                                               residual_cutoff, savgol_so3, savgol_so3_auto)
from mocapflow.analysis.auto_denoising import AutoChoice, auto_denoise, noise_gains
from mocapflow.analysis.baselines import (butterworth_euler, dwt_euler_compress, dwt_euler_denoise,
                                          tangent_lowpass)
from mocapflow.analysis.compression import Compressed, compress, decode, decompress, encode
from mocapflow.analysis.denoising import denoise, threshold_details, universal_threshold_deg
from mocapflow.analysis.distance import distance, signal_distance, sum_distance
from mocapflow.analysis.figures import plot_curves, plot_euler
from mocapflow.analysis.filters import lowpass, moving_average, remove_offset, resample, smooth_spline
from mocapflow.analysis.gapfill import fill_gaps, fill_positions
from mocapflow.analysis.noise import add_euler_noise

__all__ = [
    "distance", "signal_distance", "sum_distance",
    "Compressed", "compress", "decompress", "encode", "decode",
    "denoise", "threshold_details", "universal_threshold_deg",
    "add_euler_noise", "plot_euler", "plot_curves",
    "dwt_euler_denoise", "dwt_euler_compress", "butterworth_euler", "tangent_lowpass",
    "auto_denoise", "AutoChoice", "noise_gains",
    "butterworth_winter", "residual_cutoff", "savgol_so3", "savgol_so3_auto", "butterworth_oracle", "gcv_spline",
    "lowpass", "smooth_spline", "moving_average", "remove_offset", "resample", "fill_gaps", "fill_positions",
]
