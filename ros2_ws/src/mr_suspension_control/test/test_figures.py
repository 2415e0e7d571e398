# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""The study's figures: labels inside the figure, deflection in mm, error bars explained."""
import matplotlib

matplotlib.use('Agg')

from matplotlib.figure import Figure  # noqa: E402 - after the backend
from mr_suspension_control.study.report import write_figures  # noqa: E402
import numpy as np  # noqa: E402


def _cell(reduction):
    return {'reduction_pct': {'rms_body_accel': reduction},
            'reduction_spread_pct': {'rms_body_accel': {'std': 1.5}}}


def test_figures_keep_their_labels_and_say_what_the_error_bars_are(tmp_path, monkeypatch):
    names = ('passive', 'skyhook', 'fuzzy_gwo', 'ours', 'causal_mpc', 'clairvoyant')
    cells = {name: _cell(5.0 * i) for i, name in enumerate(names)}
    study = {'config': {'eval_seeds': list(range(12))},
             'profiles': {'paper_calibrated': {'gwo': {'history': [1.0, 0.9, 0.8]},
                                               'roads': {'iso8608_C': cells, 'pothole': cells}}}}
    n = 200
    trace = {'body_acceleration': np.sin(np.arange(n) / 10), 'deflection': np.full(n, 0.004),
             'tire_load': np.zeros(n)}
    extras = {'paper_calibrated': {'dt_s': 1e-3,
                                   'traces': {'iso8608_C': {k: trace for k in names}}}}
    saved = {}
    original = Figure.savefig

    def keep(self, path, *args, **kwargs):
        original(self, path, *args, **kwargs)  # drawn: the text extents are known now
        renderer = self.canvas.get_renderer()
        self.label_boxes = [ax.yaxis.label.get_window_extent(renderer) for ax in self.axes]
        saved[str(path).rsplit('/', 1)[-1]] = self
    monkeypatch.setattr(Figure, 'savefig', keep)
    files = write_figures(tmp_path, study, extras)
    assert (tmp_path / files['reductions']).is_file()
    bars = saved['reductions.png']
    box = bars.label_boxes[0]
    assert box.x0 >= 0 and box.y0 >= 0 and box.y1 <= bars.bbox.height, box  # not cut
    caption = ' '.join(t.get_text() for t in bars.texts)
    assert 'error bars' in caption and '12 road seeds' in caption
    history = saved['time_paper_calibrated_iso8608_C.png']
    deflection = history.axes[1]
    assert deflection.get_ylabel() == 'suspension deflection (mm)'
    assert len(deflection.lines) == 4  # not six traces over each other
    assert np.allclose(deflection.lines[0].get_ydata(), 4.0)  # 4 mm, not 0.004 m
