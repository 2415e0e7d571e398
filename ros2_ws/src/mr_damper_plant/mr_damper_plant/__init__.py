# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
mr_damper_plant: Bouc-Wen MR damper, quarter car, roads, metrics, bench, plant node.

The physics here is pure NumPy (plus numba kernels) and imports no ROS.
"""
from .damper import BoucWenDamper, z_update
from .params import DamperParams, load_damper, load_quarter_car, ParameterError, QuarterCarParams
from .quarter_car import DEFAULT_DT_S, Measurement, QuarterCar

__all__ = ['BoucWenDamper', 'z_update', 'DamperParams', 'ParameterError', 'QuarterCarParams',
           'load_damper', 'load_quarter_car', 'DEFAULT_DT_S', 'Measurement', 'QuarterCar']
