bus: {interface: vcan0, bitrate: 1000000}
drives:
  - {node: 1}
  - {node: 2}
limits: {q: [-1.5, 1.5]}
logging: {level: info}
