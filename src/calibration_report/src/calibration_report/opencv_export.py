"""OpenCV FileStorage export of a calibration result folder: DIR/opencv_calibration.yaml.

    rosrun calibration_report export_opencv DIR [--output FILE]

Layout (read it with cv::FileStorage fs(path, cv::FileStorage::READ)):

    cameras: [cam0, cam1]                   names, in calibration.yaml's order
    turntable_frame: turntable_platform
    cam0:
       image_width, image_height            int
       camera_matrix                        3x3 CV_64F
       distortion_coefficients              1x5 CV_64F (k1 k2 p1 p2 k3, OpenCV's order)
       T_platform_camera                    4x4 CV_64F, camera -> platform, metres
       R, T                                 3x3, 3x1: from the first camera to this one,
                                            X_this = R X_first + T (as cv::stereoCalibrate returns)
       rms_px                               double
"""
import argparse
import os
import sys

import numpy as np

from turntable_calibration_files.results import ResultFolder, ResultFolderError


def write_opencv(directory, path=None):
    import cv2
    result = ResultFolder(directory)
    path = path or os.path.join(result.directory, "opencv_calibration.yaml")
    tmp = path + ".tmp.yaml"  # FileStorage picks the format from the extension
    fs = cv2.FileStorage(tmp, cv2.FILE_STORAGE_WRITE)
    if not fs.isOpened():
        raise ResultFolderError("%s: cannot be written" % tmp)
    fs.writeComment(" Turntable calibration, OpenCV FileStorage export of %s" % result.calibration_path)
    fs.startWriteStruct("cameras", cv2.FileNode_SEQ)
    for c in result.cameras:
        fs.write("", c.name)
    fs.endWriteStruct()
    fs.write("turntable_frame", result.turntable_frame)
    first = result.cameras[0].T_platform_camera
    for c in result.cameras:
        fs.startWriteStruct(c.name, cv2.FileNode_MAP)
        fs.write("image_width", int(c.width))
        fs.write("image_height", int(c.height))
        fs.write("camera_matrix", np.ascontiguousarray(c.K, dtype=np.float64))
        # OpenCV's order for each model: plumb_bob and rational_polynomial as cv::calibrateCamera's
        # 5 and 8 coefficients (the latter with CALIB_RATIONAL_MODEL), equidistant as cv::fisheye's D.
        fs.write("distortion_model", c.distortion_model)
        fs.write("distortion_coefficients", np.ascontiguousarray(c.dist.reshape(1, -1), dtype=np.float64))
        fs.write("T_platform_camera", np.ascontiguousarray(c.T_platform_camera, dtype=np.float64))
        T_this_first = np.linalg.inv(c.T_platform_camera) @ first
        fs.write("R", np.ascontiguousarray(T_this_first[:3, :3]))
        fs.write("T", np.ascontiguousarray(T_this_first[:3, 3].reshape(3, 1)))
        fs.write("rms_px", float(c.rms_px))
        fs.endWriteStruct()
    fs.release()
    os.replace(tmp, path)
    return path


def main(argv=None):
    p = argparse.ArgumentParser(prog="export_opencv", description="Writes DIR/opencv_calibration.yaml "
                                "(cv::FileStorage) from a calibration result folder.")
    p.add_argument("directory")
    p.add_argument("--output", help="file to write (default DIR/opencv_calibration.yaml)")
    a = p.parse_args(argv)
    try:
        print(write_opencv(a.directory, a.output))
    except ResultFolderError as e:
        print("export_opencv: %s" % e, file=sys.stderr)
        return 1
    return 0
