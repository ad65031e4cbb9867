# MILE's sizes on the small profile (the paper's are MileConfig's defaults, benchmark/models/mile.py), and what our
# 300x smaller data set needs to drive (docs/deviations.md): four on-policy rounds after the
# offline phase (DAgger: MILE drives 32 train-town episodes in recurrent mode, the expert labels),
# the rounds' braking labels where the student stands held at 0, and the action loss of the frames that
# leave a stop and of those that brake while moving weighted 5x; and, as the released code, the BEV
# labels the camera cannot see read as background. So that its BEV draws what the camera sees (docs/deviations.md, "MILE small's camera"): the
# depth head supervised by the camera's depth (the data set's depth field, data/small.yaml), the route kept
# out of the BEV ResNet (the policy still reads it), the segmentation loss at 1.0, and the first half of
# the offline steps on single frames.
encoder: {widths: [16, 32, 64, 128], feature_channels: 32, embedding: 256, bev_widths: [16, 32, 64, 128]}
rssm: {hidden: 256, state: 128, action_embedding: 32}
decoder: {channels: [64, 64, 32, 16]}
squeeze: 256
on_policy: {rounds: 4, episodes: 32, standstill_hold: true, batch: 8}
losses: {start_weight: 5.0, brake_weight: 5.0, depth: 1.0, segmentation: 1.0}
route_to_encoder: false
single_frames: 0.5
mask_view: true  # the released code's: labels outside the camera's view read as background
