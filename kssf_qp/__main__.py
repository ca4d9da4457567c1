import sys

from kssf_qp.cli.main import main

sys.exit(main())
