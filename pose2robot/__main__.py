import sys

from pose2robot.cli.main import main

sys.exit(main())
