// SPDX-License-Identifier: GPL-3.0-or-later
package lfslam.spy;

import java.awt.image.BufferedImage;
import java.io.ByteArrayInputStream;
import java.io.IOException;
import java.lang.reflect.Field;
import java.lang.reflect.Modifier;
import java.util.HashMap;
import java.util.Map;
import javax.imageio.ImageIO;

/**
 * Turns the fields of a bot_core.image_t into something to draw. No Swing here, so that it is
 * tested without a display (tools/spy/test). Every problem with a message is a
 * {@link BadImage} with a sentence for the viewer; nothing else is thrown for any input.
 */
public final class ImageDecoder {
  // Camunits' FourCC codes, as in lcmtypes/bot_core_image_t.lcm.
  public static final int GRAY = 1497715271;
  public static final int RGB = 859981650;
  public static final int BGR = 861030210;
  public static final int RGBA = 876758866;
  public static final int BGRA = 877807426;
  public static final int MJPEG = 1196444237;
  public static final int LE_GRAY16 = 909199180;
  public static final int BE_GRAY16 = 357;
  public static final int FLOAT_GRAY32 = 842221382;

  /** Shown for depth pixels without a value (0 in a depth message, NaN, infinity). */
  public static final int UNKNOWN_RGB = 0x000060;

  /** The largest image the viewer agrees to allocate (pixels). */
  static final long MAX_PIXELS = 64L * 1024 * 1024;

  private ImageDecoder() {}

  /** A message that cannot be shown, with the reason in words. */
  public static final class BadImage extends Exception {
    private static final long serialVersionUID = 1L;

    public BadImage(String message) {
      super(message);
    }
  }

  /** What to draw, and a line about it (value range of depth, JPEG size mismatch). */
  public static final class Decoded {
    public final BufferedImage image;
    public final String info;
    /** For 16-bit and float images: the range that was stretched to black..white. */
    public final double min, max;
    public final long unknown;

    Decoded(BufferedImage image, String info, double min, double max, long unknown) {
      this.image = image;
      this.info = info;
      this.min = min;
      this.max = max;
      this.unknown = unknown;
    }
  }

  private static Map<Integer, String> names;

  /** "RGB", "FLOAT_GRAY32", ... from bot_core.image_t's constants, else the FourCC text. */
  public static synchronized String formatName(int pixelformat) {
    if (names == null) {
      names = new HashMap<>();
      try {
        for (Field f : Class.forName("bot_core.image_t").getFields()) {
          if (Modifier.isStatic(f.getModifiers()) && f.getType() == int.class
              && f.getName().startsWith("PIXEL_FORMAT_")) {
            names.put(f.getInt(null), f.getName().substring("PIXEL_FORMAT_".length()));
          }
        }
      } catch (ReflectiveOperationException | LinkageError e) {
        // Without the generated types the codes this class knows still get names.
      }
      names.putIfAbsent(GRAY, "GRAY");
      names.putIfAbsent(RGB, "RGB");
      names.putIfAbsent(BGR, "BGR");
      names.putIfAbsent(RGBA, "RGBA");
      names.putIfAbsent(BGRA, "BGRA");
      names.putIfAbsent(MJPEG, "MJPEG");
      names.putIfAbsent(LE_GRAY16, "LE_GRAY16");
      names.putIfAbsent(BE_GRAY16, "BE_GRAY16");
      names.putIfAbsent(FLOAT_GRAY32, "FLOAT_GRAY32");
    }
    String n = names.get(pixelformat);
    if (n != null) return n;
    StringBuilder cc = new StringBuilder();
    for (int i = 0; i < 4; ++i) {
      int c = (pixelformat >>> (8 * i)) & 0xff;
      cc.append(c >= 32 && c < 127 ? (char) c : '?');
    }
    return String.format("%d ('%s')", pixelformat, cc);
  }

  /**
   * Decodes one image. data may be longer than size (never read past size); depth says that 0
   * means "unknown" (lfslamd's depth messages carry a "unit" metadata entry).
   */
  public static Decoded decode(int width, int height, int rowStride, int pixelformat, int size,
                               byte[] data, boolean depth) throws BadImage {
    if (data == null) throw new BadImage("no data");
    if (size < 0 || size > data.length) {
      throw new BadImage("size " + size + " but " + data.length + " bytes of data");
    }
    if (pixelformat == MJPEG) return jpeg(width, height, size, data);
    if (width <= 0 || height <= 0) {
      throw new BadImage("bad dimensions " + width + "x" + height);
    }
    if ((long) width * height > MAX_PIXELS) {
      throw new BadImage(width + "x" + height + " is too large to show");
    }
    int bpp;
    switch (pixelformat) {
      case GRAY: bpp = 1; break;
      case RGB: case BGR: bpp = 3; break;
      case RGBA: case BGRA: case FLOAT_GRAY32: bpp = 4; break;
      case LE_GRAY16: case BE_GRAY16: bpp = 2; break;
      default:
        throw new BadImage("pixel format " + formatName(pixelformat) + " is not shown by this viewer");
    }
    long rowBytes = (long) width * bpp;
    if (rowStride < rowBytes) {
      throw new BadImage(String.format("row_stride %d is less than %d x %d bytes", rowStride, width, bpp));
    }
    long needed = (long) rowStride * (height - 1) + rowBytes;
    if (size < needed) {
      throw new BadImage(String.format("size mismatch: %dx%d %s with row_stride %d needs %d bytes, "
          + "the message has %d", width, height, formatName(pixelformat), rowStride, needed, size));
    }
    BufferedImage img = new BufferedImage(width, height, BufferedImage.TYPE_INT_RGB);
    int[] row = new int[width];
    switch (pixelformat) {
      case GRAY:
        for (int y = 0; y < height; ++y) {
          int o = y * rowStride;
          for (int x = 0; x < width; ++x) {
            int v = data[o + x] & 0xff;
            row[x] = (v << 16) | (v << 8) | v;
          }
          img.setRGB(0, y, width, 1, row, 0, width);
        }
        return new Decoded(img, "", 0, 255, 0);
      case RGB: case BGR: case RGBA: case BGRA: {
        boolean rgb = pixelformat == RGB || pixelformat == RGBA;
        for (int y = 0; y < height; ++y) {
          int o = y * rowStride;
          for (int x = 0; x < width; ++x, o += bpp) {
            int a = data[o] & 0xff, b = data[o + 1] & 0xff, c = data[o + 2] & 0xff;
            row[x] = rgb ? (a << 16) | (b << 8) | c : (c << 16) | (b << 8) | a;
          }
          img.setRGB(0, y, width, 1, row, 0, width);
        }
        return new Decoded(img, "", 0, 255, 0);
      }
      default:
        return scalar(img, width, height, rowStride, pixelformat, data, depth);
    }
  }

  private static double sample(byte[] d, int o, int pixelformat) {
    switch (pixelformat) {
      case LE_GRAY16: return (d[o] & 0xff) | ((d[o + 1] & 0xff) << 8);
      case BE_GRAY16: return ((d[o] & 0xff) << 8) | (d[o + 1] & 0xff);
      default:  // FLOAT_GRAY32, little-endian like the machines that publish it
        return Float.intBitsToFloat((d[o] & 0xff) | ((d[o + 1] & 0xff) << 8)
            | ((d[o + 2] & 0xff) << 16) | ((d[o + 3] & 0xff) << 24));
    }
  }

  /** 16-bit and float: the known values stretched from min (black) to max (white). */
  private static Decoded scalar(BufferedImage img, int width, int height, int rowStride,
                                int pixelformat, byte[] data, boolean depth) {
    int bpp = pixelformat == FLOAT_GRAY32 ? 4 : 2;
    double min = Double.POSITIVE_INFINITY, max = Double.NEGATIVE_INFINITY;
    long unknown = 0;
    for (int y = 0; y < height; ++y) {
      int o = y * rowStride;
      for (int x = 0; x < width; ++x, o += bpp) {
        double v = sample(data, o, pixelformat);
        if (Double.isNaN(v) || Double.isInfinite(v) || (depth && v == 0)) {
          ++unknown;
          continue;
        }
        min = Math.min(min, v);
        max = Math.max(max, v);
      }
    }
    boolean any = unknown < (long) width * height;
    double range = any && max > min ? max - min : 1;
    int[] row = new int[width];
    for (int y = 0; y < height; ++y) {
      int o = y * rowStride;
      for (int x = 0; x < width; ++x, o += bpp) {
        double v = sample(data, o, pixelformat);
        if (Double.isNaN(v) || Double.isInfinite(v) || (depth && v == 0)) {
          row[x] = UNKNOWN_RGB;
        } else {
          int g = (int) Math.round(255.0 * (v - min) / range);
          row[x] = (g << 16) | (g << 8) | g;
        }
      }
      img.setRGB(0, y, width, 1, row, 0, width);
    }
    String info = any ? String.format("min %s  max %s", num(min), num(max))
                      : "no known values";
    if (unknown > 0) {
      info += String.format("  unknown %d px (%.1f%%)", unknown, 100.0 * unknown / ((long) width * height));
    }
    return new Decoded(img, info, any ? min : Double.NaN, any ? max : Double.NaN, unknown);
  }

  private static String num(double v) {
    return v == Math.rint(v) && Math.abs(v) < 1e9 ? String.valueOf((long) v) : String.format("%.4g", v);
  }

  private static Decoded jpeg(int width, int height, int size, byte[] data) throws BadImage {
    BufferedImage img;
    try {
      img = ImageIO.read(new ByteArrayInputStream(data, 0, size));
    } catch (IOException | RuntimeException e) {
      throw new BadImage("JPEG does not decode: " + e.getMessage());
    }
    if (img == null) throw new BadImage("JPEG does not decode (" + size + " bytes)");
    String info = "";
    if (img.getWidth() != width || img.getHeight() != height) {
      info = String.format("the JPEG is %dx%d, the message says %dx%d", img.getWidth(),
                           img.getHeight(), width, height);
    }
    return new Decoded(img, info, 0, 255, 0);
  }
}
