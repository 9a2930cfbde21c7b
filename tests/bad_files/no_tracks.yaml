version: 1
units: deg
tracks: {}
