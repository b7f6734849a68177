// SPDX-License-Identifier: GPL-3.0-or-later
package lfslam.spy;

import java.awt.Color;
import java.awt.Dimension;
import java.awt.Font;
import java.awt.FontMetrics;
import java.awt.Graphics;
import java.awt.Graphics2D;
import java.awt.GraphicsEnvironment;
import java.awt.Rectangle;
import java.awt.RenderingHints;
import java.awt.Window;
import java.awt.image.BufferedImage;
import java.nio.charset.StandardCharsets;
import javax.swing.JDesktopPane;
import javax.swing.JFrame;
import javax.swing.JInternalFrame;
import javax.swing.JPanel;
import javax.swing.SwingUtilities;
import javax.swing.Timer;
import lcm.spy.ChannelData;

/**
 * One channel's latest bot_core.image_t: two lines of text (channel, utime, size, format, count;
 * then the value range or what is wrong with the message) over the image, scaled to fit (whole
 * multiples when it is enlarged, so pixels stay exact). Polls lcm-spy's ChannelData.last, which
 * lcm-spy sets for every message it decodes, so no second LCM subscription is opened.
 */
final class ImageViewer extends JPanel {
  private static final long serialVersionUID = 1L;
  private static final int PAD = 4;
  private static final int POLL_MS = 40;

  private final ChannelData cd;
  private final Timer timer;
  private Object shown;
  private int shownErrors = -1;
  private BufferedImage image;
  private String title;
  private String line2 = "";
  private boolean bad;
  private Dimension fitted;  // the image size the window was last fitted to
  private boolean wasShowing;

  ImageViewer(ChannelData cd) {
    this.cd = cd;
    this.title = cd.name + "  waiting for a message";
    setBackground(Color.DARK_GRAY);
    setFont(new Font(Font.MONOSPACED, Font.PLAIN, 12));
    setPreferredSize(new Dimension(480, 320));
    timer = new Timer(POLL_MS, e -> poll());
    timer.start();
  }

  /** Opens a viewer for cd: in lcm-spy's desktop pane when it gives one, else its own window. */
  static void open(JDesktopPane jdp, ChannelData cd) {
    ImageViewer v = new ImageViewer(cd);
    if (jdp == null) {
      JFrame f = new JFrame(cd.name);
      f.setDefaultCloseOperation(JFrame.DISPOSE_ON_CLOSE);
      f.add(v);
      f.pack();
      f.setLocationByPlatform(true);
      f.setVisible(true);
      return;
    }
    JInternalFrame f = new JInternalFrame(cd.name, true, true, true, true);
    f.setDefaultCloseOperation(JInternalFrame.DISPOSE_ON_CLOSE);
    f.add(v);
    f.pack();
    jdp.add(f);
    f.setVisible(true);
    try {
      f.setMaximum(true);  // follows the window that lcm-spy made for us
    } catch (java.beans.PropertyVetoException e) {
      // stays at its packed size
    }
  }

  private int headerHeight() {
    FontMetrics fm = getFontMetrics(getFont());
    return 2 * fm.getHeight() + 2 * PAD;
  }

  private void poll() {
    try {
      pollOnce();
    } catch (RuntimeException e) {  // never out of lcm-spy's event thread
      image = null;
      bad = true;
      line2 = "viewer error: " + e;
      repaint();
    }
  }

  private void pollOnce() {
    if (!isDisplayable()) {
      timer.stop();
      return;
    }
    if (isShowing()) {
      wasShowing = true;
    } else if (wasShowing) {  // lcm-spy's window was closed (it only hides it)
      timer.stop();
      Window w = SwingUtilities.getWindowAncestor(this);
      if (w != null) w.dispose();
      return;
    }
    Object m = cd.last;
    if (m == shown && cd.nerrors == shownErrors) return;
    shownErrors = cd.nerrors;
    if (m != shown) {
      shown = m;
      show(m);
    }
    repaint();
  }

  private static String meta(bot_core.image_t im, String key) {
    if (im.metadata == null) return null;
    for (bot_core.image_metadata_t md : im.metadata) {
      if (md != null && key.equals(md.key) && md.value != null) {
        return new String(md.value, 0, Math.max(0, Math.min(md.n, md.value.length)),
                          StandardCharsets.UTF_8);
      }
    }
    return null;
  }

  /** Decodes a message; never throws: a bad one becomes the red second line. */
  private void show(Object m) {
    if (!(m instanceof bot_core.image_t)) {
      image = null;
      bad = true;
      title = cd.name;
      line2 = m == null ? "no decoded message (is lfslam-lcmtypes.jar on the classpath?)"
                        : "not a bot_core.image_t: " + m.getClass().getName();
      return;
    }
    bot_core.image_t im = (bot_core.image_t) m;
    String seq = meta(im, "seq");
    String unit = meta(im, "unit");
    title = String.format("%s  utime %d  %dx%d  %s%s  #%d", cd.name, im.utime, im.width,
                          im.height, ImageDecoder.formatName(im.pixelformat),
                          seq != null ? "  seq " + seq : "", cd.nreceived);
    try {
      ImageDecoder.Decoded d = ImageDecoder.decode(im.width, im.height, im.row_stride,
          im.pixelformat, im.size, im.data, unit != null);
      image = d.image;
      bad = false;
      line2 = d.info;
      if (unit != null && !d.info.isEmpty() && !Double.isNaN(d.min)) {
        line2 = String.format("min %s %s  max %s %s", fmt(d.min), unit, fmt(d.max), unit)
            + (d.unknown > 0 ? d.info.substring(d.info.indexOf("  unknown")) : "");
      }
    } catch (ImageDecoder.BadImage e) {
      image = null;
      bad = true;
      line2 = e.getMessage();
    } catch (RuntimeException | OutOfMemoryError e) {
      image = null;
      bad = true;
      line2 = "cannot show this message: " + e;
    }
    Window w = SwingUtilities.getWindowAncestor(this);
    if (w instanceof JFrame) ((JFrame) w).setTitle(title);
    JInternalFrame f = (JInternalFrame) SwingUtilities.getAncestorOfClass(JInternalFrame.class, this);
    if (f != null) f.setTitle(title);
    // Fitted to the first image, and again when the size changes (not on each message: a size
    // the user chose stays).
    if (image != null && !new Dimension(image.getWidth(), image.getHeight()).equals(fitted)) {
      fitWindow(w);
    }
  }

  private static String fmt(double v) {
    return v == Math.rint(v) && Math.abs(v) < 1e9 ? String.valueOf((long) v) : String.format("%.4g", v);
  }

  /** Sizes the window to show the image 1:1, as far as the screen allows. */
  private void fitWindow(Window w) {
    if (w == null || getWidth() == 0) return;  // not laid out yet: the next message sizes it
    fitted = new Dimension(image.getWidth(), image.getHeight());
    FontMetrics fm = getFontMetrics(getFont());
    // Room for the title to grow (the message count) without being cut.
    int text = Math.max(fm.stringWidth(title + "000000"), fm.stringWidth(line2)) + 2 * PAD;
    Dimension want = new Dimension(Math.max(Math.max(image.getWidth(), text), 240),
                                   image.getHeight() + headerHeight());
    setPreferredSize(want);
    Rectangle screen = GraphicsEnvironment.getLocalGraphicsEnvironment().getMaximumWindowBounds();
    int width = Math.min(w.getWidth() + want.width - getWidth(), screen.width);
    int height = Math.min(w.getHeight() + want.height - getHeight(), screen.height);
    w.setSize(width, height);
    w.validate();
  }

  private void drawWrapped(Graphics2D g, FontMetrics fm, String text, int top) {
    int y = top + fm.getAscent();
    StringBuilder line = new StringBuilder();
    for (String word : text.split(" ")) {
      if (line.length() > 0 && fm.stringWidth(line + " " + word) > getWidth() - 2 * PAD) {
        g.drawString(line.toString(), PAD, y);
        y += fm.getHeight();
        line.setLength(0);
      }
      if (line.length() > 0) line.append(' ');
      line.append(word);
    }
    g.drawString(line.toString(), PAD, y);
  }

  @Override
  protected void paintComponent(Graphics g0) {
    super.paintComponent(g0);
    Graphics2D g = (Graphics2D) g0;
    FontMetrics fm = g.getFontMetrics(getFont());
    int hh = headerHeight();
    g.setColor(Color.BLACK);
    g.fillRect(0, 0, getWidth(), hh);
    g.setFont(getFont());
    g.setColor(Color.WHITE);
    g.drawString(title, PAD, PAD + fm.getAscent());
    String second = line2;
    if (cd.nerrors > 0) second += (second.isEmpty() ? "" : "  ") + "(lcm-spy decode errors " + cd.nerrors + ")";
    g.setColor(bad ? new Color(255, 90, 90) : Color.LIGHT_GRAY);
    g.drawString(second, PAD, PAD + fm.getHeight() + fm.getAscent());
    if (image == null) {
      if (bad) drawWrapped(g, fm, line2, hh + PAD);  // the whole reason, where the image would be
      return;
    }
    int aw = getWidth(), ah = getHeight() - hh;
    if (aw <= 0 || ah <= 0) return;
    double s = Math.min((double) aw / image.getWidth(), (double) ah / image.getHeight());
    if (s >= 1) {
      s = Math.floor(s);
      g.setRenderingHint(RenderingHints.KEY_INTERPOLATION, RenderingHints.VALUE_INTERPOLATION_NEAREST_NEIGHBOR);
    } else {
      g.setRenderingHint(RenderingHints.KEY_INTERPOLATION, RenderingHints.VALUE_INTERPOLATION_BILINEAR);
    }
    int w = (int) Math.round(image.getWidth() * s), h = (int) Math.round(image.getHeight() * s);
    g.drawImage(image, (aw - w) / 2, hh + (ah - h) / 2, w, h, null);
  }
}
