# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Training of the inverse models (the paper's section 3.1 data, torch networks, evaluation).

This subpackage is the only part of ``mr_inverse_model`` that imports the
forward model (``mr_damper_plant``): the training data comes from the quarter
car with the Bouc-Wen damper, and the evaluation replays the damper. The run
time (:mod:`mr_inverse_model.runtime`, :mod:`mr_inverse_model.kernels`) needs
neither it nor torch.
"""
