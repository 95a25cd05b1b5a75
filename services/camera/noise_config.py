"""Parameters of the head camera's noise model (:mod:`services.camera.noise`), with their sources.

The sensor followed is the one the paper's robot carries in its head, an Asus Xtion (seed 001,
section II): a PrimeSense structured-light sensor, the same design as the Kinect v1. Its depth
is triangulated from the disparity of a projected infrared speckle pattern, so

- the random depth error grows with the square of the distance (Khoshelham & Elberink 2012,
  "Accuracy and resolution of Kinect depth data for indoor mapping applications", Sensors 12:
  ``σ_Z = (m/f)·Z²·σ_d'`` with ``m/f = 2.85e-3 /m`` and ``σ_d' ≈ 0.5`` normalised disparity
  units, i.e. 1.4 mm at 1 m, 5.7 mm at 2 m) and with the incidence angle (Nguyen, Izadi &
  Lovell 2012, "Modeling Kinect sensor noise for improved 3D reconstruction and tracking",
  3DIMPVT: an angle term ``(0.1 mm/√Z)·θ²/(π/2 − θ)²`` and a lateral error of ~0.8 px);
- the disparity is an integer in 1/8-pixel steps, so depth is quantised in steps of
  ``(m/f)·Z²`` (2.85 mm at 1 m, 11 mm at 2 m; Khoshelham & Elberink, section 3);
- depth is missing (the driver reports 0, as OpenNI/openni2 and ROS's ``16UC1`` depth do)
  where the projector's pattern cannot be seen: in the projector's shadow beside foreground
  edges (the projector sits a baseline of 7.5 cm to one side), on dark (infrared-absorbing)
  and on grazing surfaces, and outside the working range.

Colour noise is the usual CMOS model (photon shot noise ∝ √signal plus read noise); motion blur
integrates the image motion of the camera's velocity over the exposure. Each default is a
physical value of that sensor class, chosen once; none was tuned against the marker results.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, model_validator


class CameraNoiseConfig(BaseModel):
    """The noise model's parameters; ``enabled=False`` returns the rendered images unchanged."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    enabled: bool = Field(default=True, description="apply the noise model (off: the render unchanged)")
    seed: int = Field(default=0, ge=0, description="noise seed; each frame's stream is derived from (seed, stamp)")
    # --- depth: structured light (Khoshelham & Elberink 2012; Nguyen, Izadi & Lovell 2012) ----
    disparity_per_inverse_depth: float = Field(
        default=2.85e-3,
        gt=0,
        description="m/f [1/m per disparity unit]: one disparity unit is this change of 1/Z (Khoshelham & Elberink 2012)",
    )
    disparity_noise_units: float = Field(
        default=0.5, ge=0, description="σ of the disparity measurement [disparity units] (Khoshelham & Elberink 2012)"
    )
    incidence_noise_m: float = Field(
        default=1e-4,
        ge=0,
        description="angle term of Nguyen et al. 2012: σ_θ = this/√Z · θ²/(π/2 − θ)² [m at Z = 1 m]",
    )
    lateral_noise_px: float = Field(
        default=0.8, ge=0, description="σ of where a depth pixel is sampled, per axis [px] (Nguyen et al. 2012)"
    )
    quantise_depth: bool = Field(default=True, description="round the disparity to whole units (the sensor's 1/8 px)")
    min_range_m: float = Field(default=0.5, gt=0, description="nearer than this: no reading (Xtion: 0.5-0.8 m)")
    max_range_m: float = Field(default=4.5, gt=0, description="farther than this: no reading [m]")
    projector_baseline_m: float = Field(
        default=0.075,
        ge=0,
        description="projector offset along +x of the optical frame [m]; casts the depth shadow (Kinect/Xtion 7.5 cm)",
    )
    edge_jump_m: float = Field(
        default=0.05, gt=0, description="a neighbour farther than this in depth makes a pixel a depth edge [m]"
    )
    edge_dropout_probability: float = Field(
        default=0.6, ge=0, le=1, description="chance that a depth-edge pixel reads 0 (mixed pixels, speckle loss)"
    )
    dark_luminance: float = Field(
        default=0.06,
        ge=0,
        le=1,
        description="below this luminance (0-1, of the colour image) a surface starts losing its depth",
    )
    dark_dropout_probability: float = Field(
        default=0.5, ge=0, le=1, description="chance of no reading on a pure black (luminance 0) pixel"
    )
    grazing_start_deg: float = Field(
        default=70.0, ge=0, lt=90, description="incidence angle where depth starts to drop out [deg]"
    )
    grazing_end_deg: float = Field(
        default=85.0, gt=0, le=90, description="incidence angle beyond which depth is always missing [deg]"
    )
    depth_shift_px: tuple[float, float] = Field(
        default=(0.7, -0.4),
        description="colour-depth misregistration: depth pixel (u, v) shows the scene at (u - dx, v - dy) [px]",
    )
    # --- colour: CMOS shot and read noise --------------------------------------------------
    shot_noise_dn: float = Field(
        default=0.12,
        ge=0,
        description="shot noise: variance = this × signal [DN² per DN] (a gain of ~8 electrons per DN)",
    )
    read_noise_dn: float = Field(default=1.5, ge=0, description="σ of the read noise [DN], every channel")
    # --- motion blur ----------------------------------------------------------------------------
    exposure_s: float = Field(default=0.015, ge=0, description="colour exposure time [s]; 0 = no motion blur")
    max_blur_samples: int = Field(default=16, ge=1, le=64, description="at most this many samples along the blur")

    @model_validator(mode="after")
    def _check_ranges(self) -> CameraNoiseConfig:
        if self.min_range_m >= self.max_range_m:
            raise ValueError(f"min_range_m ({self.min_range_m}) must be below max_range_m ({self.max_range_m})")
        if self.grazing_start_deg >= self.grazing_end_deg:
            raise ValueError(
                f"grazing_start_deg ({self.grazing_start_deg}) must be below grazing_end_deg ({self.grazing_end_deg})"
            )
        return self
