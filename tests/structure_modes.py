"""A structural mode on each axis (plant parameters, SI), as the graph and compiled-loop checks run
it: the elevation's by its free-free frequency and damping ratio, the azimuth's by its shaft's
stiffness and damping (gimbal_plant.params.StructureParams), two substeps for their RK4."""

STRUCTURE_ON = {
    "structure.elevation.frequency": 80.0, "structure.elevation.damping_ratio": 0.05,
    "structure.azimuth.stiffness": 250.0, "structure.azimuth.damping": 0.05,
    "integrator.substeps": 2,
}  # fmt: skip
