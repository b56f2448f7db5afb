"""Robot link: YuMi joint targets to a PLC over Modbus TCP (docs/plc.md).

Pure core: ``registers`` (map, bits, fault codes), ``codec`` (words <-> frames, CRC), ``safety`` (checks
both ends apply), ``plc_logic`` + ``robot_sim`` (the PLC side as a scan function). Adapters: ``client``
(``PlcClient``, pymodbus client) and ``emulator`` (``PlcEmulator``, pymodbus server).
"""
