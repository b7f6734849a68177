// SPDX-License-Identifier: GPL-3.0-or-later
package lfslam.spy;

import java.awt.image.BufferedImage;
import java.io.ByteArrayOutputStream;
import java.util.ArrayList;
import java.util.List;
import java.util.Random;
import javax.imageio.ImageIO;

/**
 * ImageDecoder without a display: every pixel format the viewer shows, and malformed messages
 * (wrong size, stride, dimensions, format, a broken JPEG, random bytes) give BadImage and never
 * anything else. Exits 1 naming the failed checks. Run by ctest (tools/spy/CMakeLists.txt).
 */
public final class DecoderCheck {
  private static int passed, failed;

  private static void check(boolean ok, String what) {
    if (ok) {
      ++passed;
    } else {
      ++failed;
      System.out.println("FAIL: " + what);
    }
  }

  private static int rgb(BufferedImage im, int x, int y) {
    return im.getRGB(x, y) & 0xffffff;
  }

  private static String bad(int w, int h, int stride, int fmt, int size, byte[] data, boolean depth) {
    try {
      ImageDecoder.decode(w, h, stride, fmt, size, data, depth);
      return null;
    } catch (ImageDecoder.BadImage e) {
      return e.getMessage();
    }
  }

  public static void main(String[] args) throws Exception {
    // The receive buffer lfslam-spy asks for: the URL's recv_buf_size over the property.
    check(Main.recvBufSize(null, null) == 32 << 20, "receive buffer default 32 MiB");
    check(Main.recvBufSize("udpm://239.255.76.67:7667?ttl=0", "5000") == 5000, "the property");
    check(Main.recvBufSize("udpm://239.255.76.67:7667?ttl=0&recv_buf_size=1234", "5000") == 1234,
        "the URL's recv_buf_size");
    boolean refused = false;
    try {
      Main.recvBufSize("udpm://239.255.76.67:7667?recv_buf_size=lots", null);
    } catch (IllegalArgumentException e) {
      refused = e.getMessage().contains("'lots'");
    }
    check(refused, "a recv_buf_size that is no number is refused by name");

    // GRAY with padding at the end of each row.
    byte[] g = new byte[2 * 5];
    for (int i = 0; i < g.length; ++i) g[i] = (byte) (i * 20);
    ImageDecoder.Decoded d = ImageDecoder.decode(4, 2, 5, ImageDecoder.GRAY, g.length, g, false);
    check(d.image.getWidth() == 4 && d.image.getHeight() == 2, "GRAY size");
    check(rgb(d.image, 1, 1) == 0x787878, "GRAY pixel (1,1) after the stride: " + Integer.toHexString(rgb(d.image, 1, 1)));

    // RGB and BGR: same bytes, channels swapped.
    byte[] c = {(byte) 200, 100, 50, 1, 2, 3};
    d = ImageDecoder.decode(2, 1, 6, ImageDecoder.RGB, 6, c, false);
    check(rgb(d.image, 0, 0) == 0xc86432 && rgb(d.image, 1, 0) == 0x010203, "RGB pixels");
    d = ImageDecoder.decode(2, 1, 6, ImageDecoder.BGR, 6, c, false);
    check(rgb(d.image, 0, 0) == 0x3264c8, "BGR pixel");
    byte[] c4 = {10, 20, 30, (byte) 255};
    d = ImageDecoder.decode(1, 1, 4, ImageDecoder.RGBA, 4, c4, false);
    check(rgb(d.image, 0, 0) == 0x0a141e, "RGBA pixel");

    // LE_GRAY16 depth in mm: 0 is unknown, the rest stretched min..max.
    byte[] le = {0, 0, (byte) 0xe8, 0x03, (byte) 0xd0, 0x07, (byte) 0xb8, 0x0b};  // 0, 1000, 2000, 3000
    d = ImageDecoder.decode(4, 1, 8, ImageDecoder.LE_GRAY16, 8, le, true);
    check(d.min == 1000 && d.max == 3000 && d.unknown == 1, "LE_GRAY16 range " + d.min + ".." + d.max);
    check(rgb(d.image, 0, 0) == ImageDecoder.UNKNOWN_RGB, "LE_GRAY16 unknown pixel colour");
    check(rgb(d.image, 1, 0) == 0 && rgb(d.image, 3, 0) == 0xffffff && rgb(d.image, 2, 0) == 0x808080,
          "LE_GRAY16 stretched: " + Integer.toHexString(rgb(d.image, 2, 0)));
    check(d.info.contains("min 1000") && d.info.contains("max 3000") && d.info.contains("unknown 1"),
          "LE_GRAY16 info: " + d.info);
    d = ImageDecoder.decode(4, 1, 8, ImageDecoder.LE_GRAY16, 8, le, false);
    check(d.min == 0 && d.unknown == 0, "LE_GRAY16 without depth metadata: 0 is a value");
    byte[] be = {0x03, (byte) 0xe8, 0x07, (byte) 0xd0};
    d = ImageDecoder.decode(2, 1, 4, ImageDecoder.BE_GRAY16, 4, be, true);
    check(d.min == 1000 && d.max == 2000, "BE_GRAY16 range");

    // FLOAT_GRAY32 metres, little-endian, with NaN unknown.
    float[] fv = {0.5f, Float.NaN, 2.5f, 4.5f};
    byte[] fb = new byte[16];
    for (int i = 0; i < 4; ++i) {
      int bits = Float.floatToIntBits(fv[i]);
      for (int k = 0; k < 4; ++k) fb[4 * i + k] = (byte) (bits >>> (8 * k));
    }
    d = ImageDecoder.decode(2, 2, 8, ImageDecoder.FLOAT_GRAY32, 16, fb, true);
    check(d.min == 0.5 && d.max == 4.5 && d.unknown == 1, "FLOAT_GRAY32 range " + d.min + ".." + d.max);
    check(rgb(d.image, 0, 1) == 0x808080 && rgb(d.image, 1, 0) == ImageDecoder.UNKNOWN_RGB,
          "FLOAT_GRAY32 pixels");
    check(d.info.contains("min 0.5") && d.info.contains("max 4.5"), "FLOAT_GRAY32 info: " + d.info);
    byte[] nan = new byte[8];
    int nb = Float.floatToIntBits(Float.NaN);
    for (int i = 0; i < 8; ++i) nan[i] = (byte) (nb >>> (8 * (i % 4)));
    d = ImageDecoder.decode(2, 1, 8, ImageDecoder.FLOAT_GRAY32, 8, nan, true);
    check(d.info.contains("no known values"), "all unknown: " + d.info);

    // JPEG through ImageIO, and the message's size against the JPEG's.
    BufferedImage src = new BufferedImage(32, 16, BufferedImage.TYPE_INT_RGB);
    for (int y = 0; y < 16; ++y) for (int x = 0; x < 32; ++x) src.setRGB(x, y, x < 16 ? 0xff0000 : 0x0000ff);
    ByteArrayOutputStream jpg = new ByteArrayOutputStream();
    ImageIO.write(src, "jpg", jpg);
    byte[] j = jpg.toByteArray();
    d = ImageDecoder.decode(32, 16, 0, ImageDecoder.MJPEG, j.length, j, false);
    int left = rgb(d.image, 4, 8), right = rgb(d.image, 28, 8);
    check(d.image.getWidth() == 32 && (left >> 16) > 200 && (right & 0xff) > 200, "MJPEG decodes");
    check(d.info.isEmpty(), "MJPEG of the stated size has no remark");
    d = ImageDecoder.decode(64, 16, 0, ImageDecoder.MJPEG, j.length, j, false);
    check(d.info.contains("32x16") && d.info.contains("64x16"), "MJPEG size remark: " + d.info);

    // Malformed: BadImage with a reason, nothing else.
    String r = bad(160, 120, 480, ImageDecoder.RGB, 1000, new byte[1000], false);
    check(r != null && r.contains("size mismatch") && r.contains("57600") && r.contains("1000"),
          "short RGB data: " + r);
    r = bad(10, 10, 5, ImageDecoder.GRAY, 100, new byte[100], false);
    check(r != null && r.contains("row_stride"), "stride below the width: " + r);
    check(bad(0, 10, 0, ImageDecoder.GRAY, 0, new byte[0], false) != null, "zero width");
    check(bad(-3, 10, 0, ImageDecoder.GRAY, 0, new byte[0], false) != null, "negative width");
    check(bad(100000, 100000, 100000, ImageDecoder.GRAY, 10, new byte[10], false) != null, "huge");
    check(bad(2, 2, 2, ImageDecoder.GRAY, 10, new byte[4], false) != null, "size past the data");
    check(bad(2, 2, 2, ImageDecoder.GRAY, 4, null, false) != null, "no data");
    r = bad(2, 2, 4, 1498831189, 8, new byte[8], false);
    check(r != null && r.contains("UYVY") || r != null && r.contains("1498831189"), "unsupported format: " + r);
    r = bad(32, 16, 0, ImageDecoder.MJPEG, 100, new byte[100], false);
    check(r != null && r.contains("JPEG"), "broken JPEG: " + r);
    byte[] cut = java.util.Arrays.copyOf(j, j.length / 3);
    try {
      ImageDecoder.decode(32, 16, 0, ImageDecoder.MJPEG, cut.length, cut, false);
      check(true, "truncated JPEG");
    } catch (ImageDecoder.BadImage e) {
      check(true, "truncated JPEG");
    }
    check(bad(1 << 16, 1 << 16, 1 << 16, ImageDecoder.FLOAT_GRAY32, 4, new byte[4], false) != null,
          "int overflow in the size check");

    // Random headers over random bytes: only BadImage ever comes out.
    Random rnd = new Random(7);
    int[] fmts = {ImageDecoder.GRAY, ImageDecoder.RGB, ImageDecoder.BGR, ImageDecoder.RGBA,
                  ImageDecoder.LE_GRAY16, ImageDecoder.FLOAT_GRAY32, ImageDecoder.MJPEG, 12345};
    List<String> escaped = new ArrayList<>();
    for (int i = 0; i < 3000; ++i) {
      byte[] data = new byte[rnd.nextInt(300)];
      rnd.nextBytes(data);
      int w = rnd.nextInt(40) - 5, h = rnd.nextInt(40) - 5, st = rnd.nextInt(200) - 10;
      int size = rnd.nextInt(10) == 0 ? rnd.nextInt() : rnd.nextInt(data.length + 1);
      try {
        ImageDecoder.decode(w, h, st, fmts[rnd.nextInt(fmts.length)], size, data, rnd.nextBoolean());
      } catch (ImageDecoder.BadImage e) {
        // expected for most
      } catch (Throwable t) {
        escaped.add(t.toString());
      }
    }
    check(escaped.isEmpty(), "random messages: " + escaped);
    check(ImageDecoder.formatName(ImageDecoder.FLOAT_GRAY32).equals("FLOAT_GRAY32"), "format name");

    System.out.println(passed + " checks passed, " + failed + " failed");
    System.exit(failed == 0 ? 0 : 1);
  }
}
