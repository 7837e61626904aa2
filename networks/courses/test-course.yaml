name: test-course
track_width_m: 12
segments:
- {straight: 800}
- arc: [200, 45]
- arc: [50, 45]
- {straight: 200}
- s_curve: [60, 55]
- {straight: 300}
- hairpin: [15, left]
- {straight: 120}
- arc: [45, -180]
- {straight: 200}
- arc: [100, 90]
- {straight: 600}
- arc: [400, 30]
- arc: [40, 60]
- {straight: 300}
