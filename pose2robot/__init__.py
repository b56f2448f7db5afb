"""pose2robot: teach an ABB YuMi (IRB 14000) by showing it a person.

Pipeline (one folder per stage)::

    vision/        RGB image            -> 3D skeleton (15 joints, metres, body frame)
    twins/human/   skeleton             -> corrected human digital twin (plane/line rotation theorem)
    mapping/       human twin arms      -> Bezier similarity -> YuMi twin (14 joint targets)
    twins/yumi/    YuMi digital twin    (URDF, limits, forward kinematics)
    plc/           joint targets        -> PLC over Modbus TCP (handshake, read-back, watchdog)
    service/       HTTP API + operator page;  viewer/  meshcat view;  reports/  accuracy reports
"""

__version__ = "0.1.0"
