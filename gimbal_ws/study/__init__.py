"""Design studies: parameter grids and Monte Carlo over a scenario (docs/studies.md)."""
