"""The Table 2 skills (one per file), registered by name."""

from services.policies.skills.ask_nicely import AskNicely
from services.policies.skills.base import Skill, SkillConfig, SkillError
from services.policies.skills.grasp_object import GraspObject
from services.policies.skills.press_object import PressObject
from services.policies.skills.push_object import PushObject
from services.policies.skills.put_object_in import PutObjectIn
from services.policies.skills.set_down import SafePose, SetDown
from services.policies.skills.show_object import ShowObject

SKILLS: dict[str, type[Skill]] = {
    cls.name: cls
    for cls in (GraspObject, PutObjectIn, PushObject, ShowObject, PressObject, AskNicely, SetDown, SafePose)
}

__all__ = ["SKILLS", "AskNicely", "GraspObject", "PressObject", "PushObject", "PutObjectIn", "SafePose",
           "SetDown", "ShowObject", "Skill", "SkillConfig", "SkillError"]
