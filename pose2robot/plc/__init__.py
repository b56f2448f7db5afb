"""Robot link: YuMi joint targets to a PLC over Modbus TCP (docs/plc.md).

Pure core: ``registers`` (map, state word, fault codes), ``codec`` (words <-> frames, CRC, sequence
window), ``safety`` (checks both ends apply), ``motion`` (checked targets, a move's time budget, cancel
hook, result), ``plc_logic`` + ``robot_sim`` (the PLC side as a scan function). Adapters: ``client``
(``PlcClient``, pymodbus client, the one move loop) and ``emulator`` (``PlcEmulator``, pymodbus server).
"""
