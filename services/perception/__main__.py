from motive.service import main
from services.perception.service import PerceptionService

raise SystemExit(main(PerceptionService))
