# Road mixture of ISO 8608 random roads and obstacles only (the distribution of the benchmark's
# `iso` suite), for training agents meant for road driving. Use as `config: iso_roads`; every
# other argument keeps its default.
road_mixture:
  iso8608:
    weight: 0.7
    class: {choice: [B, C, D]}
    speed: {uniform: [10.0, 30.0]}
    method: filtered_noise
  bump:
    weight: 0.12
    height: {uniform: [0.03, 0.1]}
    length: {uniform: [0.5, 1.0]}
    speed: {uniform: [5.0, 15.0]}
    position: {uniform: [5.0, 60.0]}
    base: {probability: 0.5, class: {choice: [A, B]}, method: filtered_noise}
  pothole:
    weight: 0.12
    height: {uniform: [0.03, 0.08]}
    length: {uniform: [0.5, 1.0]}
    speed: {uniform: [5.0, 15.0]}
    position: {uniform: [5.0, 60.0]}
    base: {probability: 0.5, class: {choice: [A, B]}, method: filtered_noise}
  speed_hump:
    weight: 0.06
    height: {uniform: [0.05, 0.1]}
    length: 3.7
    speed: {uniform: [4.0, 10.0]}
    position: {uniform: [5.0, 40.0]}
