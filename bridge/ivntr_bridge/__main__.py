"""``python3 -m ivntr_bridge``: the bridge process the Rust side starts.

It takes no arguments: the robot, dry run or live, and its configuration all come in the
``hello`` request, so the Rust side owns every setting and the command line stays fixed.
"""

import sys

from .session import main

if __name__ == "__main__":
    sys.exit(main())
