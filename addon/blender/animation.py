"""F-curves of an ID on Blender 4.2 to 5.x (5.0 removed Action.fcurves: layered actions keep
them in a channelbag per slot)."""


def fcurves(id_data):
    """The F-curves animating `id_data` (empty when it has no action)."""
    ad = id_data.animation_data
    if ad is None or ad.action is None:
        return []
    act = ad.action
    slot = getattr(ad, "action_slot", None)
    if slot is not None:
        from bpy_extras import anim_utils

        get = getattr(anim_utils, "action_get_channelbag_for_slot", None)
        if get is not None:
            bag = get(act, slot)
            return list(bag.fcurves) if bag is not None else []
    return list(getattr(act, "fcurves", []))


def remove_fcurve(id_data, fcurve):
    act = id_data.animation_data.action
    slot = getattr(id_data.animation_data, "action_slot", None)
    if slot is not None:
        from bpy_extras import anim_utils

        get = getattr(anim_utils, "action_get_channelbag_for_slot", None)
        if get is not None:
            get(act, slot).fcurves.remove(fcurve)
            return
    act.fcurves.remove(fcurve)


GROUP = "Meta-Handles"  # the action group of the sliders' F-curves


def prop_path(prop: str) -> str:
    return f'["{prop}"]'
