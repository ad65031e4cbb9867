"""The published agents of Table 1, rebuilt by their mechanism on the same expert data and the
same training loop: CILRS, LBC, TransFuser, Roach, LAV; the parts they share (`common`) and
the targets derived from the shards (`targets`). Imports: models, sensors, sim constants."""
