"""Controlled studies: a definition of arms, seeds and grounds, run and compared as one.

- :mod:`.definition`: the study config (``studies/<name>.yaml``) and the runs it plans;
- :mod:`.runner`: training every planned run and evaluating every cell, through the run
  and evaluation registries (cached, resumed, waited for);
- :mod:`.record`: which of the study's runs and evaluations the database holds;
- :mod:`.effects`: per-seed cell values and the paired effects with t intervals;
- :mod:`.claims`: the report's soil-minus-rigid signs the effects are set against;
- :mod:`.outputs`: the tables, files and page (``lunarexp-study``, docs/study.md).
"""
