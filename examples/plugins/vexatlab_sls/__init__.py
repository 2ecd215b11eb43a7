"""vexatlab-sls: a standard linear solid model for vexatlab (an example model plugin)."""
