from motive.service import main
from services.ltm.service import LtmService

raise SystemExit(main(LtmService))
