"""Diagnostics: probes of what the data and a trained model hold, beside the product commands.

python -m benchmark.diagnostics.labels ROOT       the expert's labels where the car stands
python -m benchmark.diagnostics.light_probe       whether the camera (or a model's latent) tells a red light
python -m benchmark.diagnostics.perception        how much of the BEV MILE's camera path learns on its own
python -m benchmark.diagnostics.sensitivity       what a trained MILE's actions and embedding depend on
"""
