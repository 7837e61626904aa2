name: course-02
track_width_m: 12
segments:
- {straight: 900}
- arc: [500, 30]
- arc: [60, 60]
- {straight: 300}
- s_curve: [40, 60]
- {straight: 200}
- arc: [30, 90]
- {straight: 800}
- hairpin: [18, right]
- {straight: 150}
- arc: [50, 180]
- {straight: 400}
- arc: [150, 90]
- {straight: 300}
