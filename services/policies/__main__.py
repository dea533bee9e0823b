from motive.service import main
from services.policies.service import PoliciesService

raise SystemExit(main(PoliciesService))
