"""Footage in Blender: a movie clip from a video or a frame folder, the scene's range and rate."""
import os

import bpy

VIDEO_EXTS = (".mp4", ".mov", ".avi", ".mkv", ".webm", ".m4v", ".mpg", ".mpeg", ".ogv")
IMAGE_EXTS = (".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff", ".exr", ".webp")


class FootageError(Exception):
    """The footage cannot be used; one sentence."""


def frame_files(folder):
    return sorted(f for f in os.listdir(folder) if f.lower().endswith(IMAGE_EXTS)
                  and os.path.isfile(os.path.join(folder, f)))


def clip_source(path):
    """The file Blender loads for footage at path: a video, or the first frame of a folder."""
    path = os.path.abspath(os.path.expanduser(path))
    if os.path.isdir(path):
        frames = frame_files(path)
        if not frames:
            raise FootageError(f"The frame folder {path} holds no images.")
        return os.path.join(path, frames[0])
    if not os.path.isfile(path):
        raise FootageError(f"The footage {path} does not exist.")
    if not path.lower().endswith(VIDEO_EXTS + IMAGE_EXTS):
        raise FootageError(f"The footage {path} is neither a video nor a frame folder.")
    return path


def clip_name(path):
    """A name for the footage: the folder or file name, or the clip's folder for frames/."""
    path = os.path.abspath(os.path.expanduser(path)).rstrip(os.sep)
    if os.path.isfile(path) and path.lower().endswith(IMAGE_EXTS):
        path = os.path.dirname(path)
    base = os.path.splitext(os.path.basename(path))[0]
    if base.lower() in ("frames", "images", "rgb", "jpegimages", "footage") or not base:
        base = os.path.basename(os.path.dirname(path)) or base
    return base or "Footage"


def load_clip(path):
    """A new MovieClip of the footage, starting at scene frame 1. Never reuses one by name."""
    src = clip_source(path)
    try:
        clip = bpy.data.movieclips.load(src, check_existing=False)
    except RuntimeError as e:
        raise FootageError(f"Blender could not open the footage {src} ({e}).") from None
    clip.name = "S3O " + clip_name(path)
    clip.frame_start = 1
    if clip.frame_duration <= 0 or clip.size[0] <= 0:
        raise FootageError(f"Blender could not read any frame of the footage {src}.")
    return clip


def set_fps(scene, fps):
    """Scene frame rate from a float (29.97 becomes 30 / 1.001)."""
    if not fps or fps <= 0:
        return
    whole = max(1, int(round(fps)))
    scene.render.fps = whole
    scene.render.fps_base = whole / float(fps)


def apply_clip(scene, clip, fps=None):
    """Scene frame range, rate and resolution from the clip (fps: for frame folders)."""
    scene.frame_start = clip.frame_start
    scene.frame_end = clip.frame_start + clip.frame_duration - 1
    set_fps(scene, clip.fps if clip.fps and clip.fps > 0 else fps)
    scene.render.resolution_x, scene.render.resolution_y = clip.size[0], clip.size[1]
    scene.render.resolution_percentage = 100
    scene.active_clip = clip


MASKS_CLIP = "S3O masks"  # the clip of the masks shown over the footage (show_masks)


def show_masks(camera_data, folder, alpha=0.5):
    """The masks of `folder` (one image per frame) in front of the camera's view at `alpha`,
    so the subject's mask shows as a veil of white over the footage: where it strays from the
    subject is where to paint corrections. Replaces masks shown before. FootageError when
    the folder holds none."""
    files = frame_files(folder) if folder and os.path.isdir(folder) else []
    if not files:
        raise FootageError(f"The mask folder {folder} holds no masks; make them first.")
    hide_masks(camera_data)
    try:
        clip = bpy.data.movieclips.load(os.path.join(folder, files[0]), check_existing=False)
    except RuntimeError as e:
        raise FootageError(f"Blender could not open the masks in {folder} ({e}).") from None
    clip.name = MASKS_CLIP
    clip.frame_start = 1
    camera_data.show_background_images = True
    bg = camera_data.background_images.new()
    bg.source = "MOVIE_CLIP"
    bg.clip = clip
    bg.use_camera_clip = False
    bg.alpha = alpha
    bg.display_depth = "FRONT"
    bg.frame_method = "STRETCH"
    return bg


def masks_shown(camera_data):
    return any(bg.clip is not None and bg.clip.name.startswith(MASKS_CLIP)
               for bg in camera_data.background_images)


def hide_masks(camera_data):
    """Takes the masks show_masks put in front away (and their clips, when nothing else
    uses them)."""
    gone = []
    for bg in list(camera_data.background_images):
        if bg.clip is not None and bg.clip.name.startswith(MASKS_CLIP):
            gone.append(bg.clip)
            camera_data.background_images.remove(bg)
    # Removing a background image leaves its clip's user count as it was, so look for uses.
    for clip in gone:
        used = (any(b.clip == clip for cam in bpy.data.cameras for b in cam.background_images) or
                any(sc.active_clip == clip for sc in bpy.data.scenes))
        if not used and clip.name in bpy.data.movieclips:
            bpy.data.movieclips.remove(clip)


def show_behind(camera_data, clip):
    """The clip as the camera's background, filling the camera frame."""
    camera_data.show_background_images = True
    bg = camera_data.background_images.new()
    bg.source = "MOVIE_CLIP"
    bg.clip = clip
    bg.use_camera_clip = False
    bg.alpha = 1.0
    bg.display_depth = "BACK"
    bg.frame_method = "STRETCH"
    return bg
