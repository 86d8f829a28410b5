"""The main job: options → run → outcome → report. The experiments (a registry of them), the
runner of one impact, the records, the claims, the report, figures and recordings, and the
worker process that predicts and renders beside the impacts (``python -m impact_bringup.job``)."""
