# Recorder service defaults (see config.py for the meaning of each field).
output: runs/recordings/motive-{time}.mcap
keys: []
queue_size: 10000
image_format: jpeg
json_views: true
report_period: 10.0
