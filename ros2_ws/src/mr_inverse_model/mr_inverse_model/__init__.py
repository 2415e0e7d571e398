# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
mr_inverse_model: Elman and BP inverse models of the MR damper (force -> current).

The run time (:mod:`.runtime`, :mod:`.weight_files`) is NumPy only; torch is
needed only to train (:mod:`.networks`, :mod:`.train`), so importing this
package does not import torch.
"""
from .runtime import (BPInverse, elman_step, ElmanInverse, InverseModelError, load_inverse,
                      NetworkInverse, QuasiStaticForceBand)
from .weight_files import default_weights_path, InverseWeights, load_weights, save_weights

__all__ = ['BPInverse', 'ElmanInverse', 'InverseModelError', 'NetworkInverse',
           'QuasiStaticForceBand', 'elman_step', 'load_inverse', 'InverseWeights',
           'default_weights_path', 'load_weights', 'save_weights']
