"""Monte Carlo campaigns: many dispersed flights, batched (not in the paper).

- :mod:`.spec`: the campaign file (distributions, per-flight seeds) and the core objects of a batch;
- :mod:`.wind`: Eq. 59 with a phase plus a Dryden turbulence field, for one flight or a batch;
- :mod:`.metrics`: per-flight metrics accumulated sample by sample (the table's columns);
- :mod:`.run`: chunks of flights in this process or on dask.distributed, resume, replay;
- :mod:`.results`: the summary (P(ground contact) with its Clopper-Pearson interval, percentiles);
- :mod:`.figures`: fan chart, clearance histogram, clearance against each dispersed parameter.

The batch itself is the core's sampled loop, :mod:`tf_core.stepper`.
"""
