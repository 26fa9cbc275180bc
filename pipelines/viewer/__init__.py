"""The motion viewer: `python -m pipelines view` writes one self-contained HTML page."""
