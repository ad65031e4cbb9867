# MILE on the paper profile: the paper's sizes (MileConfig's defaults, benchmark/models/mile.py) and the released
# code's label preprocessing, the BEV labels the camera cannot see read as background (mask_view;
# the ci profile keeps them, docs/deviations.md).
mask_view: true
