# SPDX-License-Identifier: MIT
# ros2_canopen's bus.yml for `omnisim serve --profile cia402` (docs/cia402.md):
# put it and omnisim.eds in config/NAME/ of a configuration package that is
# built with cogen_dcf(NAME).
options:
  dcf_path: "@BUS_CONFIG_PATH@"

master:
  node_id: 127
  driver: "ros2_canopen::MasterDriver"
  package: "canopen_master_driver"
  sync_period: 10000          # us: one SYNC per can.period
  heartbeat_producer: 100     # ms; each drive watches it at 3 times that

defaults:
  dcf: "omnisim.eds"          # /usr/share/omnisim/omnisim.eds, copied beside bus.yml
  driver: "ros2_canopen::Cia402Driver"
  package: "canopen_402_driver"
  polling: true               # the driver reads its objects every period
  period: 10                  # ms
  heartbeat_producer: 100     # ms (0x1017)
  heartbeat_consumer: true    # each drive watches the master (0x1016)
  sdo:
    - {index: 0x6060, sub_index: 0, value: 9}      # cyclic synchronous velocity
    - {index: 0x6083, sub_index: 0, value: 10000}  # profile acceleration, rpm/s (PV)
    - {index: 0x6084, sub_index: 0, value: 10000}  # profile deceleration, rpm/s (PV)
  tpdo:
    1:
      enabled: true
      cob_id: "auto"
      transmission: 0x01
      mapping:
        - {index: 0x6041, sub_index: 0}   # statusword
        - {index: 0x6061, sub_index: 0}   # modes of operation display
    2:
      enabled: true
      cob_id: "auto"
      transmission: 0x01
      mapping:
        - {index: 0x6064, sub_index: 0}   # position actual value, increments
        - {index: 0x606C, sub_index: 0}   # velocity actual value, rpm
    3:
      enabled: false                      # the factory TPDO3 and 4 off
    4:
      enabled: false
  rpdo:
    1:
      enabled: true
      cob_id: "auto"
      mapping:
        - {index: 0x6040, sub_index: 0}   # controlword
        - {index: 0x6060, sub_index: 0}   # modes of operation
    2:
      enabled: true
      cob_id: "auto"
      mapping:
        - {index: 0x60FF, sub_index: 0}   # target velocity, rpm
    3:
      enabled: false                      # the factory RPDO3 and 4 off
    4:
      enabled: false

nodes:
  wheel_1: {node_id: 1}
  wheel_2: {node_id: 2}
  wheel_3: {node_id: 3}
