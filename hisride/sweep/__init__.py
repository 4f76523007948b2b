"""Design sweeps at scale: a batched evaluator of the ride table over many
designs, sweeps and multi-objective optimisation on Dask (issue 13).

Needs the ``sweep`` extra (``pip install 'hisride[sweep]'``: dask.distributed,
pyarrow, pymoo, tqdm) for the runner; the evaluator needs only numpy."""

from .paths import apply, build, expand, vehicle_dict

__all__ = ["apply", "build", "expand", "vehicle_dict"]
