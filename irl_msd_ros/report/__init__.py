# Copyright 2026 The irl_msd_ros authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.
"""
``irl-msd reproduce`` (``make report``): the thesis' chapter 5 re-run on this package.

Three modules: :mod:`.compute` runs the experiments and returns JSON-ready records,
:mod:`.figures` draws figures 5.1-5.9 from them (matplotlib, the ``report`` extra) and
:mod:`.writing` writes ``README.md`` comparing each number with the thesis'.
"""

from irl_msd_ros.report.compute import compute, ReportConfig, THESIS
from irl_msd_ros.report.figures import FIGURES
from irl_msd_ros.report.writing import claims, reproduce, summary

__all__ = ['claims', 'compute', 'FIGURES', 'ReportConfig', 'reproduce', 'summary', 'THESIS']
