name: check-a
track_width_m: 12
segments:
- {straight: 650}
- arc: [250, 60]
- arc: [70, 30]
- {straight: 250}
- hairpin: [18, left]
- {straight: 180}
- arc: [55, -180]
- {straight: 300}
- s_curve: [45, 50]
- {straight: 350}
- arc: [35, 90]
- {straight: 250}
