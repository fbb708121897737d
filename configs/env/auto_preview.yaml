# QuarterCarMRAutoPreview-v0: QuarterCarMRAuto-v0 (configs/env/auto.yaml) with a road preview,
# as a camera or lidar gives it: the road height r(t + tau) under the tyre's path at ten
# look-ahead times up to 0.5 s (at 20 m/s: 1 to 10 m ahead), appended to the observation
# after the sensed signals. Exact by default (a road is a pure function of its spec, seed and
# t); preview_noise adds Gaussian noise of that sd [m] to every value.
config: auto
preview: [0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5]
preview_noise: 0.0
